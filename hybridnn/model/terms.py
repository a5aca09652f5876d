"""The task kinds and the arm's model at one state.

``Task`` names the task rows a controller works in: ``"planar"`` (world x, y),
``"position"`` (world x, y, z) or ``"pose"`` (position, then orientation);
[`RobotTerms`][] holds what
[`hybridnn.model.robot.RobotModel.terms`][hybridnn.model.robot.RobotModel.terms] computes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

from hybridnn._jit import kernel

Task = Literal["planar", "position", "pose"]
#: Task dimension ``m`` of each task: planar (x, y), 3-D position, 6-D pose.
TASK_DIMS: dict[str, int] = {"planar": 2, "position": 3, "pose": 6}


@dataclass(frozen=True)
class RobotTerms:
    """The arm's model at one state ``(q, q')`` (Eq. 1-4).

    Attributes:
        q: Joint configuration, shape ``(nq,)``.
        v: Joint velocity ``q'``, shape ``(nv,)``.
        M: Inertia matrix, ``(nv, nv)``, symmetric positive definite (Property 1).
        C: Coriolis matrix ``V_m`` with ``M' - 2 C`` skew-symmetric (Property 2).
        G: Generalised gravity ``G(q)``, ``(nv,)``.
        J: Task Jacobian, ``(m, nv)``: linear rows (world-aligned) then angular rows.
        Jdot: Its time derivative ``J'``, ``(m, nv)``.
        position: Tool point in the world frame [m], ``(3,)``.
        rotation: Tool orientation in the world frame, ``(3, 3)``.
        x: Translational task coordinates [m]: ``(2,)`` planar, else ``(3,)``.
    """

    q: np.ndarray
    v: np.ndarray
    M: np.ndarray
    C: np.ndarray
    G: np.ndarray
    J: np.ndarray
    Jdot: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    x: np.ndarray


class DynamicsModel(Protocol):
    """Anything that gives ``M, C, G`` at a state: a `RobotModel` or a closed form."""

    def terms(self, q: npt.ArrayLike, v: npt.ArrayLike) -> RobotTerms:
        """``M``, ``C``, ``G`` (and the task kinematics) at ``(q, q')``."""
        ...


@kernel
def polarization(v: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``((v + w) / 2, (v - w) / 2)``: ``C(q, v) w = Gamma(s) - Gamma(d)`` by RNEA.

    See [`RobotModel.h`][hybridnn.model.robot.RobotModel.h].
    """
    return 0.5 * (v + w), 0.5 * (v - w)
