"""The joint reference of a Cartesian path: what a trajectory controller hands an admittance.

ros2_controllers' ``admittance_controller`` adds its offset to a *joint* reference that a
controller before it in the chain sends (``joint_trajectory_controller``, or
``~/joint_references``). The scenario's path is Cartesian, so its joint reference is
made here by closed-loop differential inverse kinematics, integrated as a state:

``q_ref' = J+(q_ref) (xd' + k (xd - x(q_ref)))`` (for a pose task also ``-k log3(R Rd^T)``
in the rotation rows), ``J+`` the least-squares inverse ``J^T (J J^T)^-1``, from the start
configuration. The feedforward ``xd'`` follows the path; the gain ``k`` removes the drift
of the integration.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hybridnn._checks import positive
from hybridnn.control.references import Profile
from hybridnn.model.robot import RobotModel
from hybridnn.model.rotations import orientation_error


class JointReference(NamedTuple):
    """The joint reference at one instant.

    Attributes:
        q: Reference configuration ``(nq,)``.
        v: Reference joint velocity ``(nv,)`` [rad/s].
        position: The tool point at ``q`` ``(3,)`` [m].
        rotation: The tool rotation at ``q`` ``(3, 3)``.
    """

    q: np.ndarray
    v: np.ndarray
    position: np.ndarray
    rotation: np.ndarray


class JointPath:
    """The path's joint reference, its state the offset from the start ``(nv,)``.

    Args:
        robot: The arm (an own copy is kept: its ``pin.Data`` is this path's).
        motion_ref: Desired tool path [m].
        q0: Start configuration ``(nq,)``.
        orientation: A pose task's desired rotation ``(3, 3)`` (ignored otherwise).
        gain: ``k`` [1/s].
    """

    def __init__(
        self,
        robot: RobotModel,
        motion_ref: Profile,
        q0: np.ndarray,
        orientation: np.ndarray,
        gain: float = 50.0,
    ) -> None:
        self.robot = robot.copy()
        self.motion_ref = motion_ref
        self.q0 = np.asarray(q0, dtype=float).copy()
        self.orientation = np.asarray(orientation, dtype=float)
        self.gain = positive(gain, "gain")
        self.nx = 2 if robot.task == "planar" else 3

    def at(self, t: float, offset: np.ndarray) -> JointReference:
        """The reference at time ``t`` [s] for the state ``offset`` ``(nv,)``."""
        q = self.robot.integrate(self.q0, offset)
        position, rotation, J = self.robot.kinematics(q)
        xd = self.motion_ref(t)
        twist = np.zeros(self.robot.m)
        nx = self.nx
        twist[:nx] = xd.rate[:nx] + self.gain * (xd.value[:nx] - position[:nx])
        if self.robot.m == 6:
            twist[3:] = -self.gain * orientation_error(rotation, self.orientation)[0]
        v = J.T @ np.linalg.solve(J @ J.T, twist)
        return JointReference(q, v, position, rotation)
