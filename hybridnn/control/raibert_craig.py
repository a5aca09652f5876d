"""Hybrid position/force control of Raibert and Craig (reference 1 of the paper).

M. H. Raibert and J. J. Craig, "Hybrid Position/Force Control of Manipulators",
ASME J. Dynamic Systems, Measurement and Control 103(2), 1981.

A selection matrix ``S = n n^T`` from the surface normal splits the task space: along
the normal, PI control of the force error plus velocity damping; in the tangent plane
(and the orientation rows), PD control of the position error. The task force is mapped
to torques with ``J^T``, plus gravity compensation from the nominal model:

``f = S [n (Fd + kf (Fd - F) + ki int(Fd - F) dt) - Kd x'] + P [-Kp e - Kd e']``,
``tau = J^T f + G_nominal(q)`` (plus joint damping in the null space of a redundant arm),
inside the paper's controller's soft start, touch cap and torque limits
([`Envelope`][hybridnn.control.envelope.Envelope]).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hybridnn._checks import positive, vector
from hybridnn.control.cartesian import CartesianBase, TaskState


class RaibertCraigController(CartesianBase):
    """Raibert-Craig hybrid position/force controller behind the controller interface.

    Extra args (keywords): ``kf`` (proportional force gain, dimensionless, default 1)
    and ``ki`` (integral force gain [1/s], default 30). With the Cartesian gains
    (omega = 20 rad/s, zeta = 1) they are the best combination of
    ``examples/tune_baselines.py`` that also stays in contact over the paper's full 15 s
    (docs, "Side by side").

    Its adaptive state is the force-error integral ``int(Fd - F) dt`` [N s].
    """

    name = "raibert-craig"

    def __init__(self, *args: Any, kf: float = 1.0, ki: float = 30.0, **kwargs: Any) -> None:
        """See [`CartesianBase`][]; ``kf`` and ``ki`` above."""
        super().__init__(*args, **kwargs)
        self.kf = positive(kf, "kf", allow_zero=True)
        self.ki = positive(ki, "ki", allow_zero=True)
        self._integral = np.zeros(self.p)

    def get_state(self) -> np.ndarray:
        """The force-error integral, one per force direction ``(p,)`` [N s]."""
        return self._integral.copy()

    def set_state(self, state: np.ndarray) -> None:
        """Set the force-error integral.

        Raises:
            ShapeError: for a vector that is not of size ``p``.
        """
        self._integral = vector(state, self.p, "force integral").copy()

    def released(self, planes: np.ndarray, force: np.ndarray, force_desired: np.ndarray) -> None:
        """After the touch cap's loading, the integral set so the push equals the force.

        What the integral wound up to on the approach (a push toward a surface not yet
        reached) would press past ``Fd`` once the cap lets go: it restarts from the value
        at which the law's push along the normal is the force measured there (bumpless).
        """
        if self.ki > 0.0:
            err = force_desired - force
            start = (force - force_desired - self.kf * err) / self.ki
            self._integral[planes] = start[planes]

    def monitor(self) -> dict[str, float]:
        """The largest magnitude of the force integral [N s]."""
        return {"force_integral": float(np.abs(self._integral).max())}

    def reset_state(self) -> None:
        """Clear the force integrator; a new start."""
        super().reset_state()
        self._integral = np.zeros(self.p)

    def task_force(self, state: TaskState, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The selection-matrix law: PI on the force along the normals, PD along the surface."""
        fd = state.desired_force()  # Fd, ramped in by the soft start
        err = fd - force  # one per force direction
        # The integral also runs off contact (it then pushes the tool back to the surface);
        # its contribution is clamped to 5 |Fd| + 10 N, and it stops integrating outward at
        # the clamp (anti-windup), leaving room to cancel a gravity model error. As in a
        # discrete PI, the command uses the integral including this sample's error (one
        # sample less lag than the stored state: 0.013 N instead of 0.031 N on the paper's
        # wall with these gains).
        integral = self._integral + err * self.period
        rate = err.copy()
        if self.ki > 0.0:
            cap = (5.0 * np.abs(state.fd.value) + 10.0) / self.ki
            rate[(np.abs(integral) >= cap) & (integral * err > 0.0)] = 0.0
            integral = np.clip(integral, -cap, cap)
        f_normal = fd + self.kf * err + self.ki * integral
        e, ed = state.e, state.ed
        f = (
            self.N.T @ f_normal
            - self.S @ (self.Kd @ state.xdot)
            - self.P @ (self.Kp @ e + self.Kd @ ed)
        )
        return f, rate
