"""The FZI cartesian compliance controller: a spring to the path plus the force error.

Ported from fzi-forschungszentrum-informatik/cartesian_controllers,
``cartesian_compliance_controller/src/cartesian_compliance_controller.cpp``
(``computeComplianceError``: the stiffness, in the compliance frame, times the motion
error, plus the force controller's error), ``cartesian_motion_controller/src/
cartesian_motion_controller.cpp`` (``computeMotionError``: target minus current, the
distance and the angle each clamped to 1), with the values of
``cartesian_compliance_controller/README.md`` and ``cartesian_controller_simulation/config/
controller_manager.yaml`` (stiffness 500 N/m and 20 N m/rad; ``p`` 0.05 and ``d`` 0.005 on
the translations, ``p`` 1.5 on the rotations; ``error_scale`` 0.5; one iteration), on the
forward-dynamics solver of [`forward_dynamics`][hybridnn.control.anchors.forward_dynamics].

``e = R K R^T (x_target - x) - w + N^T Fd`` (``R`` the tool's rotation, the compliance
frame): the target is the path. At rest ``e = 0``, so along a normal the spring and the
force error balance, ``K d = Fd - F`` with ``d`` the depth below the path: on a surface of
stiffness ``k`` the force settles at ``Fd / (1 + K / k)`` (the law's own steady error,
4.8 % at 500 N/m on 1e4 N/m).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnn._checks import per_axis
from hybridnn.control.anchors.forward_dynamics import ForwardDynamicsController
from hybridnn.control.interface import Measurement

#: The README's stiffness (x, y, z, rx, ry, rz) [N/m, N m/rad].
STIFFNESS = (500.0, 500.0, 500.0, 20.0, 20.0, 20.0)
#: The README's proportional gains.
P_GAINS = (0.05, 0.05, 0.05, 1.5, 1.5, 1.5)
#: The README's derivative gains [s].
D_GAINS = (0.005, 0.005, 0.005, 0.0, 0.0, 0.0)
#: ``computeMotionError``'s clamps: largest distance [m] and angle [rad].
MAX_DISTANCE, MAX_ANGLE = 1.0, 1.0


class CartesianComplianceController(ForwardDynamicsController):
    """FZI's compliance controller: ``f = error_scale PD(R K R^T (x_t - x) - w + N^T Fd)``.

    Extra args (keywords): ``stiffness`` (``STIFFNESS``), ``p_gains`` (``P_GAINS``),
    ``d_gains`` (``D_GAINS``), and those of
    [`ForwardDynamicsController`][hybridnn.control.anchors.forward_dynamics.ForwardDynamicsController].
    """

    name = "fzi-compliance"

    def __init__(
        self,
        *args: Any,
        stiffness: npt.ArrayLike = STIFFNESS,
        p_gains: npt.ArrayLike = P_GAINS,
        d_gains: npt.ArrayLike = D_GAINS,
        **kwargs: Any,
    ) -> None:
        """See the class and its base's arguments."""
        stiff6 = per_axis(stiffness, "stiffness")
        super().__init__(*args, p_gains=p_gains, d_gains=d_gains, **kwargs)
        self.stiffness6 = stiff6

    def spring(self, rotation: np.ndarray) -> np.ndarray:
        """``R K R^T`` per 3 x 3 block, in task rows (the compliance frame is the tool)."""
        K = np.zeros((6, 6))
        K[:3, :3] = rotation @ np.diag(self.stiffness6[:3]) @ rotation.T
        K[3:, 3:] = rotation @ np.diag(self.stiffness6[3:]) @ rotation.T
        return K if self.m == 6 else K[: self.nx, : self.nx]

    def motion_error(self, position: np.ndarray, rotation: np.ndarray, t: float) -> np.ndarray:
        """Target minus current, the distance and the angle each clamped (``(m,)``)."""
        e = self.pose_error(position, rotation, self.motion_ref(t).value, self.orientation)
        nx = self.nx
        dist = float(np.linalg.norm(e[:nx]))
        if dist > MAX_DISTANCE:
            e[:nx] *= MAX_DISTANCE / dist
        if self.m == 6:
            angle = float(np.linalg.norm(e[3:]))
            if angle > MAX_ANGLE:
                e[3:] *= MAX_ANGLE / angle
        return e

    def error(
        self, t: float, position: np.ndarray, rotation: np.ndarray, measurement: Measurement
    ) -> np.ndarray:
        """The spring's wrench toward the path plus the force error ``(m,)``."""
        spring = self.spring(rotation) @ self.motion_error(position, rotation, t)
        return spring - self.wrench(measurement) + self.desired_wrench(self.force_ref(t).value)
