"""The FZI cartesian controllers' forward-dynamics solver: a virtual arm that moves under a wrench.

Ported from fzi-forschungszentrum-informatik/cartesian_controllers,
``cartesian_controller_base/src/ForwardDynamicsSolver.cpp`` (the virtual model and its
integration), ``src/IKSolver.cpp`` (``synchronizeJointPositions``, ``applyJointLimits``),
``src/cartesian_controller_base.cpp`` (``computeJointControlCmds``: ``error_scale`` times
the PD of ``src/PDController.cpp``, ``p e + d (e - e_last) / dt``).

The virtual model is the arm's kinematics with every moving link given ``link_mass``
(0.1 kg, the source's default) at its joint and an inertia of 1e-6 kg m^2, and the end
effector one of 1 kg and 1 kg m^2 at the tool frame, no gravity. Each control cycle the
virtual joints are set to the measured ones, and for each internal step of
``dt = 0.02 s`` (the source's internal period, whatever the control rate):

``q'' = H^-1 J^T f``, ``q <- q + q' dt``, ``q' <- 0.9 (q' + q'' dt)`` (the source's "10 %
global damping"), the positions clamped to the joint limits;

``f = error_scale PD(error)`` is the net Cartesian input, each law's own error. The virtual
positions and velocities are the joint command, which the
[`JointLoop`][hybridnn.control.anchors.joint_loop.JointLoop] tracks on the torque interface.
At rest the virtual arm has ``J^T f = 0``: the law drives its error to zero.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from hybridnn._checks import per_axis, positive
from hybridnn.control.anchors.base import AnchorController, AnchorOutput
from hybridnn.control.anchors.joint_loop import JointGains, JointLoop
from hybridnn.control.interface import Measurement
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.robot import RobotModel

#: The source's internal period of the virtual model [s] (``internal_period``).
INTERNAL_PERIOD = 0.02
#: The source's velocity damping per internal step (``m_current_velocities *= 0.9``).
VELOCITY_KEEP = 0.9


class VirtualModel:
    """The solver's generic arm: light links, a unit end effector, no gravity.

    Args:
        robot: The arm (its kinematics; its masses are replaced).
        link_mass: Mass of every moving link [kg] (the source's ``link_mass``, 0.1).

    Attributes:
        model: The virtual Pinocchio model.
    """

    def __init__(self, robot: RobotModel, link_mass: float = 0.1) -> None:
        self.link_mass = positive(link_mass, "link_mass")
        model = robot.model.copy()
        model.gravity = pin.Motion.Zero()
        small = np.diag([1e-6] * 3)
        for i in range(1, model.njoints):
            model.inertias[i] = pin.Inertia(self.link_mass, np.zeros(3), small)
        frame = model.frames[robot.frame_id]
        tool = frame.placement.act(pin.Inertia(1.0, np.zeros(3), np.eye(3)))
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + tool
        model.armature[:] = 0.0
        self.model, self.data = model, model.createData()
        self._lower = np.tril(np.ones((model.nv, model.nv), dtype=bool), -1)

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """The virtual joint-space inertia ``H(q)`` ``(nv, nv)``."""
        H = pin.crba(self.model, self.data, q).copy()
        H[self._lower] = H.T[self._lower]
        return H

    def acceleration(self, q: np.ndarray, J: np.ndarray, f: np.ndarray) -> np.ndarray:
        """``H^-1 J^T f``: the virtual arm's joint acceleration under the task input ``f``."""
        return np.linalg.solve(self.inertia(q), J.T @ f)


class ForwardDynamicsController(AnchorController):
    """What the FZI force and compliance controllers share (see the module).

    Extra args (keywords):
        p_gains: Proportional gain per axis (x, y, z, rx, ry, rz) of the PD on the error.
        d_gains: Derivative gain per axis [s].
        error_scale: The common factor on the PD's output (the README's 0.5).
        iterations: Internal steps per control cycle.
        link_mass: The virtual links' mass [kg] (0.1).
        joint_gains: The inner loop's
            ([`JointGains`][hybridnn.control.anchors.joint_loop.JointGains]).

    Its state: the virtual joint velocity ``(nv,)`` [rad/s], the PD's last error ``(m,)`` and
    the joint loop's integral ``(nv,)``.
    """

    def __init__(
        self,
        *args: Any,
        p_gains: npt.ArrayLike,
        d_gains: npt.ArrayLike,
        error_scale: float = 0.5,
        iterations: int = 1,
        link_mass: float = 0.1,
        joint_gains: JointGains | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, **kwargs)
        rows = np.arange(6) if self.m == 6 else np.arange(self.nx)
        self.p_gains = per_axis(p_gains, "p_gains")[rows]
        self.d_gains = per_axis(d_gains, "d_gains")[rows]
        self.error_scale = positive(error_scale, "error_scale", allow_zero=True)
        if not isinstance(iterations, int) or iterations < 1:
            raise ConfigurationError(
                f"iterations must be a whole number >= 1, got {iterations!r}", param="iterations"
            )
        self.iterations = iterations
        self.virtual = VirtualModel(self.robot, link_mass)
        self.kinematics = self.robot.copy()  # the virtual arm's poses, its own pin.Data
        self.loop = JointLoop(self.robot, self.nominal, self.q0, joint_gains)
        lo, hi = self.robot.lower_limits, self.robot.upper_limits
        self._limited = (self.robot.nq == self.robot.nv) & np.isfinite(lo) & np.isfinite(hi)
        self.reset_state()

    def initial_state(self) -> np.ndarray:
        """Virtual velocity, the PD's last error, the loop's integral: zero (the source's start)."""
        return np.zeros(2 * self.nv + self.m)

    @abstractmethod
    def error(
        self, t: float, position: np.ndarray, rotation: np.ndarray, measurement: Measurement
    ) -> np.ndarray:
        """The law's Cartesian error ``(m,)`` at a virtual pose (base-aligned task rows)."""

    def clamp(self, q: np.ndarray) -> np.ndarray:
        """The source's ``applyJointLimits``: positions clamped into their limits."""
        if not self._limited.any():
            return q
        lo, hi = self.robot.lower_limits, self.robot.upper_limits
        return np.where(self._limited, np.clip(q, lo, hi), q)

    def evaluate(self, measurement: Measurement) -> AnchorOutput:
        """The command and the state's rate at the measured state."""
        t, q, v = measurement.t, measurement.q, measurement.v
        n, m = self.nv, self.m
        u0, e_last0, integral = np.split(self._state, [n, n + m])
        u, e_last, qv = u0.copy(), e_last0.copy(), q.copy()  # synchronized with the arm
        dt = INTERNAL_PERIOD
        for _ in range(self.iterations):
            position, rotation, J = self.kinematics.kinematics(qv)
            e = self.error(t, position, rotation, measurement)
            f = self.error_scale * (self.p_gains * e + self.d_gains * (e - e_last) / dt)
            e_last = e
            acc = self.virtual.acceleration(qv, J, f)
            qv = self.clamp(self.robot.integrate(qv, u * dt))
            u = VELOCITY_KEEP * (u + acc * dt)
        tau, e_joint = self.loop.torque(q, v, qv, u, integral)
        T = self.period
        rate = np.concatenate([(u - u0) / T, (e_last - e_last0) / T, e_joint])
        terms = self.terms(q, v)
        fd = self.force_ref(t).value
        cmd = {"q_command": qv, "v_command": u}
        # The scenario's path is reported as the desired position, whether the law has it.
        return self.output(terms, tau, fd, self.motion_ref(t), state_rate=rate, **cmd)
