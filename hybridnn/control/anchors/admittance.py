"""ros2_controllers' admittance controller, on the joint loop of a torque-controlled arm.

Ported from ros-controls/ros2_controllers, ``admittance_controller``
(``include/admittance_controller/admittance_rule_impl.hpp``: ``apply_parameters_update``,
``calculate_admittance_rule``, ``process_wrench_measurements``;
``src/admittance_controller.cpp``: the wrench reference added to the sensor's reading;
the defaults of ``src/admittance_controller_parameters.yaml`` and, for the values that file
leaves to the user, ``test/test_params.yaml``).

The law, per control period ``T``, in the tool's (control) frame ``R``:

- the F/T reading (the surface on the tool, ``-w``) plus the wrench reference
  ``W_ref = N^T Fd`` is smoothed, ``W_f <- a (-w + W_ref) + (1 - a) W_f``
  (``filter_coefficient`` ``a``);
- the admittance offset ``X = x(q) - x(q_ref)`` (position, and the rotation vector of
  ``R(q) R(q_ref)^T``) from the measured joints, its rate ``X' = J q_a'``;
- ``X'' = R M^-1 (sel * R^T W_f - D R^T X' - K R^T X)`` with ``D = 2 zeta sqrt(M K)`` per
  axis (its damping-ratio formula), mapped to joints by the damped least-squares inverse
  ``J^T (J J^T + alpha I)^-1``, less ``joint_damping q_a'``; integrated as the source does,
  ``q_a' += q_a'' T``, then ``q_a += q_a' T``;
- the joint command is the path's joint reference plus the offset:
  ``q_ref + q_a``, ``q_ref' + q_a'`` ([`JointPath`][hybridnn.control.anchors.joint_path.JointPath]),
  tracked by the [`JointLoop`][hybridnn.control.anchors.joint_loop.JointLoop].

At rest the offset obeys ``K X = sel * (F_ext + W_ref)``: along the normal ``K x = Fd - F``,
so on a surface of stiffness ``k`` the force settles at ``Fd k / (k + K_n)`` (the law's own
steady error, 2 % at the default 214.3 N/m on 1e4 N/m).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnn._checks import per_axis, positive
from hybridnn.control.anchors.base import AnchorController, AnchorOutput
from hybridnn.control.anchors.joint_loop import JointGains, JointLoop
from hybridnn.control.anchors.joint_path import JointPath
from hybridnn.control.interface import Measurement
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.rotations import orientation_error

#: ``test/test_params.yaml``: mass per axis (x, y, z, rx, ry, rz) [kg, kg m^2].
MASS = (5.5, 6.6, 7.7, 8.8, 9.9, 10.10)
#: ``test/test_params.yaml``: damping ratio per axis.
DAMPING_RATIO = (2.828427,) * 6
#: ``test/test_params.yaml``: stiffness per axis [N/m, N m/rad].
STIFFNESS = (214.1, 214.2, 214.3, 214.4, 214.5, 214.6)


def damping(mass: np.ndarray, stiffness: np.ndarray, ratio: np.ndarray) -> np.ndarray:
    """The source's damping per axis: ``D = 2 zeta sqrt(M K)`` [N s/m, N m s/rad]."""
    return ratio * 2.0 * np.sqrt(mass * stiffness)


class AdmittanceController(AnchorController):
    """ros2_controllers' mass-damper-spring admittance per selected axis (see the module).

    Extra args (keywords), the source's defaults:
        mass: Per axis ``(6,)`` or one number (``MASS``).
        damping_ratio: Per axis (``DAMPING_RATIO``); ``D = 2 zeta sqrt(M K)``.
        stiffness: Per axis (``STIFFNESS``) [N/m, N m/rad].
        selected_axes: Per axis, 1 to take part (all by default).
        filter_coefficient: The F/T smoothing ``a`` per control period (0.05).
        joint_damping: The joint-space damping of the offset [1/s] (5).
        alpha: The damped inverse's damping (the kinematics plugin's 0.01).
        joint_gains: The inner loop's
            ([`JointGains`][hybridnn.control.anchors.joint_loop.JointGains]).

    Its state: the filtered wrench ``(m,)``, the joint offset and its rate ``(nv,)`` each,
    the path's joint reference ``(nv,)`` and the joint loop's integral ``(nv,)``.
    """

    name = "admittance"

    def __init__(
        self,
        *args: Any,
        mass: npt.ArrayLike = MASS,
        damping_ratio: npt.ArrayLike = DAMPING_RATIO,
        stiffness: npt.ArrayLike = STIFFNESS,
        selected_axes: npt.ArrayLike = (1, 1, 1, 1, 1, 1),
        filter_coefficient: float = 0.05,
        joint_damping: float = 5.0,
        alpha: float = 0.01,
        joint_gains: JointGains | None = None,
        **kwargs: Any,
    ) -> None:
        """See [`AnchorController`][hybridnn.control.anchors.base.AnchorController]."""
        super().__init__(*args, **kwargs)
        mass6 = per_axis(mass, "mass")
        if np.any(mass6 <= 0.0):
            raise ConfigurationError(
                f"mass must be positive on every axis, got {mass!r}", param="mass"
            )
        stiff6 = per_axis(stiffness, "stiffness")
        if np.any(stiff6 < 0.0):
            raise ConfigurationError(
                f"stiffness must be zero or positive on every axis, got {stiffness!r}",
                param="stiffness",
            )
        ratio6 = per_axis(damping_ratio, "damping_ratio")
        rows = self.axis_rows()
        self.mass = mass6[rows]
        self.stiffness = stiff6[rows]
        self.damping = damping(mass6, stiff6, ratio6)[rows]
        self.selected = (per_axis(selected_axes, "selected_axes") != 0.0).astype(float)[rows]
        self.filter_coefficient = positive(filter_coefficient, "filter_coefficient")
        self.joint_damping = positive(joint_damping, "joint_damping", allow_zero=True)
        self.alpha = positive(alpha, "alpha", allow_zero=True)
        self.loop = JointLoop(self.robot, self.nominal, self.q0, joint_gains)
        self.path = JointPath(self.robot, self.motion_ref, self.q0, self.orientation)
        self.reset_state()

    def axis_rows(self) -> np.ndarray:
        """Which of the source's six axes the task's rows are."""
        return np.arange(6) if self.m == 6 else np.arange(self.nx)

    def initial_state(self) -> np.ndarray:
        """Filtered wrench, joint offset, its rate, the path's offset, the loop's integral: 0."""
        return np.zeros(self.m + 4 * self.nv)

    def split(self, state: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(W_f, q_a, q_a', path offset, loop integral)`` of a state vector."""
        m, n = self.m, self.nv
        cut = [m, m + n, m + 2 * n, m + 3 * n]
        return tuple(np.split(state, cut))

    def evaluate(self, measurement: Measurement) -> AnchorOutput:
        """The command and the state's rate at the measured state."""
        t, q, v = measurement.t, measurement.q, measurement.v
        T = self.period
        wf, qa, va, offset, integral = self.split(self._state)
        terms = self.terms(q, v)
        ref = self.path.at(t, offset)
        fd = self.force_ref(t).value
        # The F/T reading is the surface on the tool; the wrench reference is added to it.
        reading = -self.wrench(measurement) + self.desired_wrench(fd)
        wf_new = wf + self.filter_coefficient * (reading - wf)
        X = np.zeros(self.m)
        X[: self.nx] = terms.position[: self.nx] - ref.position[: self.nx]
        if self.m == 6:
            X[3:] = orientation_error(terms.rotation, ref.rotation)[0]
        Xdot = terms.J @ va
        R = self.block_rotation(terms.rotation)  # control frame = the tool
        f_ctrl = self.selected * (R.T @ wf_new)
        acc_c = (f_ctrl - self.damping * (R.T @ Xdot) - self.stiffness * (R.T @ X)) / self.mass
        J = terms.J
        acc = J.T @ np.linalg.solve(J @ J.T + self.alpha * np.eye(self.m), R @ acc_c)
        acc -= self.joint_damping * va
        va_new = va + acc * T
        qa_new = qa + va_new * T  # the source's order: the rate first, then the position
        q_cmd = self.robot.integrate(ref.q, qa_new)
        tau, e = self.loop.torque(q, v, q_cmd, ref.v + va_new, integral)
        rate = np.concatenate([(wf_new - wf) / T, va_new, acc, ref.v, e])
        xd = self.motion_ref(t)
        cmd = {"q_command": q_cmd, "v_command": ref.v + va_new}
        return self.output(terms, tau, fd, xd, state_rate=rate, **cmd)
