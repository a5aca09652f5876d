"""What the anchor laws share: the task's wrench and pose error in the arm's task rows, one state.

The anchors' sources are written for six Cartesian axes in the robot's base frame. Here
they act on the rows the scenario's task has ([`RobotModel`][hybridnn.model.robot.RobotModel]:
``planar`` x, y; ``position`` x, y, z; ``pose`` x, y, z and the three rotations, linear rows
first, world-aligned, at the tool point, as KDL's and PhysX's Jacobians are), with the
library's sign conventions ([`hybridnn.control.interface`][hybridnn.control.interface]):

- [`wrench`][hybridnn.control.anchors.base.AnchorController.wrench]: the
  wrench the tool exerts on the surface, from the 6-axis sensor where the plant gives one
  ([`Measurement.wrench`][hybridnn.control.interface.Measurement]), else the normal forces
  along their normals ``N^T F``; a force/torque sensor reads its opposite (the surface on the
  tool);
- [`desired_wrench`][hybridnn.control.anchors.base.AnchorController.desired_wrench]:
  ``N^T Fd``, the desired force along each normal (the normals point into the surface);
- the pose error ``target - current`` (position, then the rotation vector of ``Rd R^T``).

Every law's memory (a filter, an integral, a virtual model's velocity) is one flat state
vector with a rate. A source's discrete update ``s+ = f(s)`` is written as the rate
``(f(s) - s) / T`` over the control period ``T``, so a sampled step (the state advanced by
``T`` times its rate) is the source's update exactly, and the continuous mode integrates
the same law as an ODE.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnn._checks import vector
from hybridnn.control.cartesian import CartesianOutput
from hybridnn.control.interface import Controller, Measurement
from hybridnn.control.references import Profile, Reference
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.robot import RobotModel
from hybridnn.model.rotations import orientation_error, rotation_matrix
from hybridnn.model.surface import Surface
from hybridnn.model.terms import DynamicsModel, RobotTerms

_EMPTY = np.zeros(0)


@dataclass(slots=True, kw_only=True)
class AnchorOutput(CartesianOutput):
    """One step of an anchor law: the Cartesian output and, for a law on a joint loop, its command.

    Attributes:
        q_command: The joint position command the joint loop tracks ``(nq,)``, or None for
            a law that commands torques directly.
        v_command: The joint velocity command ``(nv,)``, or None.
    """

    q_command: np.ndarray | None = None
    v_command: np.ndarray | None = None


class AnchorController(Controller):
    """A controller ported from another project, on the arm's torque interface.

    Args:
        robot: The controller's model of the arm (its kinematics are the true ones).
        surface: The surface as the controller knows it (its normals).
        force_ref: Desired force along each normal [N].
        motion_ref: Desired tool path [m] (translational task coordinates).
        nominal: The model whose gravity (and, where a law needs it, inertia) the
            controller uses: the scenario's nominal model.
        q0: Start configuration ``(nq,)``.
        period: Control period [s].
        orientation: A pose task's desired tool rotation ``(3, 3)``; the start's if None.

    Attributes:
        N: The normals in task rows ``(p, m)``.
        S: Projector onto the force directions ``(m, m)``.
        P: Projector onto the motion directions ``I - S``.
    """

    def __init__(
        self,
        robot: RobotModel,
        surface: Surface,
        force_ref: Profile,
        motion_ref: Profile,
        nominal: DynamicsModel,
        q0: npt.ArrayLike,
        *,
        period: float = 1e-3,
        orientation: npt.ArrayLike | None = None,
    ) -> None:
        super().__init__(robot.nq, robot.nv, surface.p, period)
        self.robot = robot
        self.surface = surface
        self.force_ref = force_ref
        self.motion_ref = motion_ref
        self.nominal = nominal
        self.q0 = vector(q0, robot.nq, "q0")
        self.m = robot.m
        self.nx = 2 if robot.task == "planar" else 3
        self.N = surface.task_normals(robot.task)
        self.S = self.N.T @ np.linalg.solve(self.N @ self.N.T, self.N)
        self.P = np.eye(self.m) - self.S
        start = robot.terms(self.q0, np.zeros(robot.nv))
        if orientation is not None and not isinstance(orientation, np.ndarray | list | tuple):
            raise ConfigurationError(
                f"{self.name} holds one tool rotation; a moving one "
                f"({type(orientation).__name__}, a curved surface's) is not among its inputs: "
                "use a plane, or a controller that follows the normal (hybridnn)",
                param="orientation",
            )
        self.orientation = (
            rotation_matrix(orientation, "orientation")
            if orientation is not None
            else start.rotation.copy()
        )
        # A subclass with memory calls reset_state() once its own settings are in place.
        self._state = _EMPTY

    # ------------------------------------------------------------------ state
    def initial_state(self) -> np.ndarray:
        """The state at the start of a run (a law with memory overrides this)."""
        return _EMPTY

    def reset_state(self) -> None:
        """Back to the state at the start of a run."""
        self._state = self.initial_state()

    def get_state(self) -> np.ndarray:
        """A copy of the law's state as a flat vector (empty for a law without memory)."""
        return self._state.copy()

    def set_state(self, state: np.ndarray) -> None:
        """Replace the law's state by a vector of `get_state`'s size.

        Raises:
            ShapeError: for a vector of the wrong size.
        """
        self._state = vector(state, self._state.size, f"{self.name} state").copy()

    # ------------------------------------------------------------------ task rows
    def task_rows(self, six: np.ndarray) -> np.ndarray:
        """The task's rows of a world-aligned 6-vector (force or linear part first)."""
        six = np.asarray(six, dtype=float)
        return six[: self.nx].copy() if self.m < 6 else six.copy()

    def block_rotation(self, R: np.ndarray) -> np.ndarray:
        """``diag(R, R)`` in task rows ``(m, m)``: a frame's axes in world-aligned rows."""
        if self.m < 6:
            return R[: self.nx, : self.nx].copy()
        out = np.zeros((6, 6))
        out[:3, :3] = out[3:, 3:] = R
        return out

    def wrench(self, m: Measurement) -> np.ndarray:
        """The wrench the tool exerts on the surface, in task rows ``(m,)`` [N, N m]."""
        if m.wrench is not None:
            return self.task_rows(m.wrench)
        return self.N.T @ np.asarray(m.force, dtype=float)

    def desired_wrench(self, fd: np.ndarray) -> np.ndarray:
        """``N^T Fd``: the desired force along each normal, in task rows ``(m,)`` [N]."""
        return self.N.T @ np.asarray(fd, dtype=float)

    def pose_error(
        self, position: np.ndarray, rotation: np.ndarray, target: np.ndarray, Rd: np.ndarray
    ) -> np.ndarray:
        """``target - current`` in task rows: position, then the rotation vector of ``Rd R^T``."""
        e = np.zeros(self.m)
        e[: self.nx] = target[: self.nx] - position[: self.nx]
        if self.m == 6:
            e[3:] = -orientation_error(rotation, Rd)[0]
        return e

    def terms(self, q: np.ndarray, v: np.ndarray) -> RobotTerms:
        """The arm's terms at the measured state (no checks: the interface made them)."""
        return self.robot.terms(q, v, check=False)

    def output(
        self,
        terms: RobotTerms,
        tau: np.ndarray,
        fd: np.ndarray,
        xd: Reference,
        **kw: Any,
    ) -> AnchorOutput:
        """The step's output: the command, the desired force, the task position and the path's."""
        return AnchorOutput(
            tau=tau,
            force_desired=np.asarray(fd, dtype=float),
            x=terms.x,
            x_desired=np.asarray(xd.value, dtype=float)[: self.nx],
            condition=float(np.linalg.cond(terms.J)),
            **kw,
        )
