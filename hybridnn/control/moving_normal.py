"""The law on a curved surface: ``K``, ``K+``, ``K-`` and their rates where the tool is.

The paper takes ``K`` constant (Eq. 5, a plane). On a curved surface
([`hybridnn.model.curved`][hybridnn.model.curved]) the stiffness row is
``K(x) = k [n(x)^T, 0]`` (the orientation rows zero) with ``n(x)`` the local normal, so
``F' = K(x) x'`` still holds (``n = grad d``). The references of Eq. (24)-(26) keep their
form with ``K+``, ``K-`` and ``Fbar``'s direction taken at ``x``; ``qr''`` gains
``J+ ((K+)' v_f + (K-)' v_x)`` with the projectors' rates from

    K' = k [n'^T, 0],    n' = H(x) x',    H = grad n

([`force_projector_rates`][hybridnn.control.decomposition.force_projector_rates], written
out for its one row). The
approach cap's gap is the exact distance: the local plane's offset ``n . x - d``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hybridnn.control.kernels import ReferenceGains
from hybridnn.model.terms import TASK_DIMS


class MovingNormal:
    """The reference kernel's surface settings at the tool, for a curved surface.

    Args:
        surface: The surface as the controller knows it (a
            [`CurvedSurface`][hybridnn.model.curved.CurvedSurface]).
        task: The robot's task (``"planar"``, ``"position"``, ``"pose"``).
        touch: The controller's [`TouchCap`][hybridnn.control.shaping.TouchCap]; its
            offsets and normals follow the tool too.
    """

    def __init__(self, surface: Any, task: str, touch: Any) -> None:
        """Store the surface; nothing evaluated yet."""
        self.surface, self.task, self.touch = surface, task, touch
        self._rows = 2 if task == "planar" else 3
        self._eye = np.eye(TASK_DIMS[task])

    def __call__(
        self, gains: ReferenceGains, position: np.ndarray, velocity: np.ndarray, m: int
    ) -> tuple[ReferenceGains, np.ndarray]:
        """The gains and the task normals ``(1, m)`` at ``position`` moving at ``velocity``."""
        x = np.zeros(3)
        x[: position.size] = position
        v = np.zeros(3)
        v[: position.size] = velocity
        d, n, H = self.surface.geometry(x)
        k, rows = self.surface.stiffness, self._rows
        normals = np.zeros((1, m))  # PlaneSurface.task_normals of the tangent plane
        normals[0, :rows] = n[:rows]
        K = k * normals
        K_dot = np.zeros((1, m))
        K_dot[0, :rows] = k * (H @ v)[:rows]
        # One row: force_projectors and force_projector_rates with S = K K^T a number.
        S = float(K[0] @ K[0])
        K_plus = K.T / S
        K_minus = self._eye - K_plus @ K
        S_dot = 2.0 * float(K_dot[0] @ K[0])
        K_plus_rate = K_dot.T / S - K_plus * (S_dot / S)
        K_minus_rate = -(K_plus_rate @ K + K_plus @ K_dot)
        offsets = gains.offsets
        if offsets.size:  # the approach cap's gap: the distance to the surface
            offsets = np.array([n @ x - d])
            self.touch.offsets, self.touch.normals = offsets, normals
        new = gains._replace(
            K=K,
            K_plus=K_plus,
            K_minus=K_minus,
            offsets=offsets,
            K_plus_rate=K_plus_rate,
            K_minus_rate=K_minus_rate,
        )
        return new, normals
