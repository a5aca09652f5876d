"""Impedance control (Hogan, 1985) with the paper's interface.

N. Hogan, "Impedance Control: An Approach to Manipulation", ASME J. Dynamic Systems,
Measurement and Control 107(1), 1985.

A Cartesian spring-damper pulls the tool toward a set point ``x0`` placed behind the
surface so that, with the known surface stiffness ``kappa`` (the paper's Assumption 2),
the steady force is the desired one: along the normal the spring ``k`` and the surface
are in series, so ``x0 = xd (tangent) + n (n . x_e + Fd / kappa + Fd / k)``. Gravity is
compensated with the nominal model:

``f = -Kp (x - x0) - Kd (x' - x0')`` (orientation rows: log error), with ``Kp`` along
the normal replaced by ``k``; ``tau = J^T f + G_nominal(q)``, plus joint damping in the
null space of a redundant arm, inside the paper's controller's soft start, touch cap and
torque limits ([`Envelope`][hybridnn.control.envelope.Envelope]).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hybridnn._checks import positive
from hybridnn.control.cartesian import CartesianBase, TaskState

_NO_STATE = np.zeros(0)


class ImpedanceController(CartesianBase):
    """Hogan's impedance controller toward a set point behind the surface.

    Extra arg (keyword): ``normal_stiffness`` ``k`` [N/m] of the spring along the normal
    (default 1e4 N/m: with omega = 20 rad/s and zeta = 1, the best of
    ``examples/tune_baselines.py`` on the paper's case):
    lower is gentler on impact and slower to reach the force.
    """

    name = "impedance"

    def __init__(self, *args: Any, normal_stiffness: float = 1e4, **kwargs: Any) -> None:
        """See [`CartesianBase`][]; ``normal_stiffness`` above."""
        super().__init__(*args, **kwargs)
        self.k = positive(normal_stiffness, "normal_stiffness")
        self.Kp = self.P @ self.Kp @ self.P + self.k * self.S

    def task_force(self, state: TaskState, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The spring-damper toward the set point behind each plane (its spring times ``s``)."""
        fd, xd, s = state.fd, state.xd, state.s
        nx = self._nx
        # Each set point's depth along its normal: surface + Fd/kappa + Fd/k (springs in
        # series); the offset from xd along the normals that puts every plane there. The
        # soft start scales the spring (e is s (x - xd)) and the set point's rate.
        kappa = np.array([pl.stiffness for pl in self.surface.planes])
        depth = fd.value * (1.0 / kappa + 1.0 / self.k)
        depth_rate = fd.rate * (1.0 / kappa + 1.0 / self.k)
        N3 = self.N[:, :nx]
        planes = np.array([pl.normal[:nx] @ pl.point[:nx] for pl in self.surface.planes])
        NNt = N3 @ N3.T
        e0 = state.e.copy()
        e0[:nx] -= s * (N3.T @ np.linalg.solve(NNt, planes + depth - N3 @ xd.value))
        ed0 = state.ed.copy()
        ed0[:nx] -= s * (N3.T @ np.linalg.solve(NNt, depth_rate - N3 @ xd.rate))
        return -(self.Kp @ e0) - self.Kd @ ed0, _NO_STATE
