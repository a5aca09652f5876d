"""The joint-level loop under a position-controlled arm: a joint reference tracked on torques.

ros2_control arms and the FZI controllers command joint positions and velocities; the
robot's drives track them. Here that inner loop is the joint-level impedance of the FZI
controllers' own simulator (fzi-forschungszentrum-informatik/cartesian_controllers,
``cartesian_controller_simulation/src/mujoco_simulator.cpp``: ``ctrl = stiff (q_cmd - q) +
damp (v_cmd - v)`` per joint) with the nominal model's gravity added, as a torque-controlled
arm's position mode has it, and the integral of the error that a drive's position loop
has (its velocity loop is a PI), so that a held load leaves no steady tracking error:

``tau = Kp e + Kd (v_ref - v) + Ki int(e) dt + G_nominal(q)``, ``e = q_ref - q``.

Without the integral the FZI force controller, whose command is always its virtual step
ahead of the measured joints, settles where that step's torque balances the contact:
7.0 N for 10 N on the panda's table.

The sources publish no gains for a robot's own position loop (the simulator's are for its
six-joint arm), so the gains here are ours: per joint the three poles at ``-omega`` on its
own inertia ``I = M(q0)_jj`` (``Kp = 3 omega^2 I``, ``Kd = 3 omega I``, ``Ki = omega^3 I``),
one number for any arm ([`JointGains`][]).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybridnn._checks import positive
from hybridnn.model.robot import RobotModel
from hybridnn.model.terms import DynamicsModel


@dataclass(frozen=True)
class JointGains:
    """The joint loop's bandwidth on each joint's own inertia.

    Attributes:
        omega: Where each joint's three poles are [rad/s] (50: a stiff position loop, well
            inside what a 1 kHz sampled loop holds).
    """

    omega: float = 50.0


class JointLoop:
    """Tracks a joint reference with a PID on the torque interface, over the nominal gravity.

    The integral is the controller's state (the loop holds none): ``torque`` takes it,
    and its rate is the error ``e``.

    Args:
        robot: The arm (its inertia at ``q0`` sets the gains; its manifold the error).
        nominal: The model whose gravity is added.
        q0: Start configuration ``(nq,)``.
        gains: Bandwidth ([`JointGains`][]).

    Attributes:
        kp: Joint stiffness ``(nv,)`` [N m/rad].
        kd: Joint damping ``(nv,)`` [N m s/rad].
        ki: Joint integral gain ``(nv,)`` [N m/(rad s)].
    """

    def __init__(
        self,
        robot: RobotModel,
        nominal: DynamicsModel,
        q0: np.ndarray,
        gains: JointGains | None = None,
    ) -> None:
        self.robot = robot
        self.nominal = nominal
        self.gains = gains or JointGains()
        omega = positive(self.gains.omega, "omega")
        inertia = np.diag(robot.terms(q0, np.zeros(robot.nv)).M).copy()
        self.kp = 3.0 * omega**2 * inertia
        self.kd = 3.0 * omega * inertia
        self.ki = omega**3 * inertia
        self._zero = np.zeros(robot.nv)

    def torque(
        self,
        q: np.ndarray,
        v: np.ndarray,
        q_ref: np.ndarray,
        v_ref: np.ndarray,
        integral: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(tau, e)``: the torque [N m] and the error ``q_ref - q``, the integral's rate.

        Args:
            q: Measured configuration ``(nq,)``.
            v: Measured joint velocity ``(nv,)``.
            q_ref: Joint position command ``(nq,)``.
            v_ref: Joint velocity command ``(nv,)``.
            integral: The error's integral so far ``(nv,)`` [rad s].
        """
        gravity = self.nominal.terms(q, self._zero).G
        e = self.robot.difference(q, q_ref)
        return self.kp * e + self.kd * (v_ref - v) + self.ki * integral + gravity, e
