"""Hybrid position/force control of Raibert and Craig (reference 1 of the paper).

M. H. Raibert and J. J. Craig, "Hybrid Position/Force Control of Manipulators",
ASME J. Dynamic Systems, Measurement and Control 103(2), 1981.

A selection matrix ``S = n n^T`` from the surface normal splits the task space: along
the normal, PI control of the force error plus velocity damping; in the tangent plane
(and the orientation rows), PD control of the position error. The task force is mapped
to torques with ``J^T``, plus gravity compensation from the nominal model:

``f = S [n (Fd + kf (Fd - F) + ki int(Fd - F) dt) - Kd x'] + P [-Kp e - Kd e']``,
``tau = J^T f + G_nominal(q)`` (plus joint damping in the null space of a redundant arm).
"""

from __future__ import annotations

import numpy as np

from hybridnn._checks import positive
from hybridnn.control.cartesian import CartesianBase
from hybridnn.control.hybrid import ControlOutput


class RaibertCraigController(CartesianBase):
    """Raibert-Craig hybrid position/force controller with the paper's interface.

    Extra args (keywords): ``kf`` (proportional force gain, dimensionless, default 1)
    and ``ki`` (integral force gain [1/s], default 30). With the Cartesian gains
    (omega = 20 rad/s, zeta = 1) they are the best combination of
    ``examples/tune_baselines.py`` that also stays in contact over the paper's full 15 s
    (README, "Side by side").
    """

    compensator = "raibert-craig"

    def __init__(self, *args, kf: float = 1.0, ki: float = 30.0, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__(*args, **kwargs)
        self.kf = positive(kf, "kf", allow_zero=True)
        self.ki = positive(ki, "ki", allow_zero=True)
        self._integral = 0.0

    def reset(self) -> None:
        """Clear the force integrator."""
        self._integral = 0.0

    def _step(self, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray) -> ControlOutput:
        terms, xd, e, ed = self._state(t, q, v)
        fd = self.force_ref(t)
        err = float(fd.value[0] - F[0])
        # The integral also runs off contact (it then pushes the tool back to the surface);
        # clamping its contribution to 5 |Fd| + 10 N keeps it from winding up while leaving
        # room to cancel a gravity model error along the normal.
        self._integral += err * self.period
        if self.ki > 0.0:
            cap = (5.0 * abs(float(fd.value[0])) + 10.0) / self.ki
            self._integral = min(max(self._integral, -cap), cap)
        f_normal = fd.value[0] + self.kf * err + self.ki * self._integral
        xdot = terms.J @ v
        f = self.n * f_normal - self.S @ (self.Kd @ xdot) - self.P @ (self.Kp @ e + self.Kd @ ed)
        G = self.nominal.terms(q, v).G
        tau = terms.J.T @ f + G + self._null_damping(terms, v)
        return self._output(terms, tau, fd.value, xd)
