"""What the classic Cartesian controllers share: task state, task inertia, orientation PD.

Used by [`hybridnn.control.raibert_craig`][hybridnn.control.raibert_craig] and
[`hybridnn.control.impedance`][hybridnn.control.impedance]; both command ``tau = J^T f +
G_nominal(q)`` with a task-space force ``f`` and gravity from a nominal model.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnn._checks import positive, vector
from hybridnn.control.interface import Controller, ControlOutput, Measurement
from hybridnn.control.references import Profile, Reference
from hybridnn.model.robot import RobotModel
from hybridnn.model.rotations import orientation_error
from hybridnn.model.surface import Surface
from hybridnn.model.terms import DynamicsModel, RobotTerms


@dataclass(frozen=True)
class CartesianGains:
    """Gains from a natural frequency and a damping ratio on the task-space inertia.

    ``Kp = omega^2 Lambda`` and ``Kd = 2 zeta omega Lambda`` with
    ``Lambda = (J M^-1 J^T)^-1`` at the start configuration, so the same numbers suit a
    heavy and a light arm.

    Attributes:
        omega: Natural frequency of the position loop [rad/s].
        zeta: Damping ratio.
    """

    omega: float = 20.0
    zeta: float = 1.0

    def matrices(self, robot: RobotModel, q0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(Kp, Kd)`` of shape ``(m, m)`` at ``q0``."""
        positive(self.omega, "omega")
        positive(self.zeta, "zeta")
        t = robot.terms(q0, np.zeros(robot.nv))
        Lam = np.linalg.inv(t.J @ np.linalg.solve(t.M, t.J.T))
        Lam = 0.5 * (Lam + Lam.T)
        return self.omega**2 * Lam, 2 * self.zeta * self.omega * Lam


@dataclass(slots=True, kw_only=True)
class CartesianOutput(ControlOutput):
    """One step of a Cartesian controller: the common output and the condition of ``J``.

    Attributes:
        condition: Condition number of ``J``.
    """

    condition: float

    def diagnostics(self) -> dict[str, float | np.ndarray]:
        """The condition number of ``J``."""
        return {"condition": self.condition}


class CartesianBase(Controller):
    """Shared state of a Cartesian controller: task state, gains, null-space damping."""

    def __init__(
        self,
        robot: RobotModel,
        surface: Surface,
        force_ref: Profile,
        motion_ref: Profile,
        nominal: DynamicsModel,
        q0: npt.ArrayLike,
        *,
        gains: CartesianGains | None = None,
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
        self.gains = gains or CartesianGains()
        self.Kp, self.Kd = self.gains.matrices(robot, self.q0)
        # Joint damping in the null space of J (redundant arms): without it the
        # self-motion is undamped under J^T f control.
        M0 = robot.terms(self.q0, np.zeros(robot.nv)).M
        self.D_null = 2.0 * self.gains.zeta * self.gains.omega * np.diag(np.diag(M0))
        self.N = surface.task_normals(robot.task)  # (p, m), zero in orientation rows
        self.S = self.N.T @ np.linalg.solve(self.N @ self.N.T, self.N)  # the force directions
        self.P = np.eye(robot.m) - self.S  # the motion directions
        self.orientation = None if orientation is None else np.asarray(orientation, float)
        self._nx = 2 if robot.task == "planar" else 3

    def _state(
        self, t: float, q: np.ndarray, v: np.ndarray
    ) -> tuple[RobotTerms, Reference, np.ndarray, np.ndarray]:
        terms = self.robot.terms(q, v, check=False)
        xdot = terms.J @ v
        nx = self._nx
        xd = self.motion_ref(t)
        e = np.zeros(self.robot.m)  # x - xd, with the SO(3) log error in orientation rows
        ed = np.zeros(self.robot.m)
        e[:nx] = terms.x - xd.value
        ed[:nx] = xdot[:nx] - xd.rate
        if self.orientation is not None:
            e[3:] = orientation_error(terms.rotation, self.orientation)[0]
            ed[3:] = xdot[3:]
        return terms, xd, e, ed

    def _null_damping(self, terms: RobotTerms, v: np.ndarray) -> np.ndarray:
        """``N^T (-D v)`` with ``N = I - J+ J``: damps the self-motion, leaves the task alone."""
        if self.robot.nv == self.robot.m:
            return np.zeros(self.robot.nv)
        J = terms.J
        N = np.eye(self.robot.nv) - np.linalg.pinv(J) @ J
        return N.T @ (-self.D_null @ v)

    def _output(
        self, terms: RobotTerms, tau: np.ndarray, fd: np.ndarray, xd: Reference, **kw: Any
    ) -> CartesianOutput:
        return CartesianOutput(
            tau=tau,
            force_desired=fd,
            x=terms.x,
            x_desired=xd.value,
            condition=float(np.linalg.cond(terms.J)),
            **kw,
        )

    def evaluate(self, measurement: Measurement) -> CartesianOutput:
        """The command at the current state (see the subclass)."""
        m = measurement
        return self._command(m.t, m.q, m.v, m.force)

    @abstractmethod
    def _command(self, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray) -> CartesianOutput:
        """The subclass's control law."""
