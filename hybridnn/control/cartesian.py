"""What the classic Cartesian controllers share: task state, task inertia, orientation PD.

Used by [`hybridnn.control.raibert_craig`][hybridnn.control.raibert_craig] and
[`hybridnn.control.impedance`][hybridnn.control.impedance]; both command ``tau = J^T f +
G_nominal(q)`` with a task-space force ``f`` ([`CartesianBase.task_force`][]) and gravity
from a nominal model, inside the paper's controller's soft start, touch cap and torque
limits ([`Envelope`][hybridnn.control.envelope.Envelope]).
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from hybridnn._checks import positive, vector
from hybridnn.control.envelope import Envelope, cap_speeds, touch_limited
from hybridnn.control.interface import Controller, ControlOutput, Measurement
from hybridnn.control.references import Profile, Reference
from hybridnn.control.shaping import CommandLimits, TouchCap, limit_command, soft_ramp
from hybridnn.exceptions import ConfigurationError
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


class TaskState(NamedTuple):
    """The task at one step, as a Cartesian law sees it, the soft start applied.

    The soft start scales what drives the law and leaves its damping whole, as the paper's
    controller scales its reference velocity (``qr' <- s qr'``): the errors are ``s (x -
    xd)`` and ``x' - s xd'``, and a law ramps its desired force with ``s`` from the start's
    ([`desired_force`][hybridnn.control.cartesian.TaskState.desired_force]). At ``s = 0``
    the arm is held, damped, by the gravity model.

    Attributes:
        terms: The arm's kinematics and dynamics at ``(q, q')``.
        xdot: The task velocity ``J q'`` ``(m,)``.
        e: ``s (x - xd)`` ``(m,)`` (the SO(3) log error in orientation rows) [m, rad].
        ed: ``x' - s xd'`` ``(m,)``.
        fd: The desired force ``(p,)`` [N], as the profile gives it.
        xd: The desired path, as the profile gives it.
        s: The soft start's ``s``, from 0 to 1 (1 after it, or without one).
        force_start: The force measured at the first step ``(p,)`` [N].
    """

    terms: RobotTerms
    xdot: np.ndarray
    e: np.ndarray
    ed: np.ndarray
    fd: Reference
    xd: Reference
    s: float
    force_start: np.ndarray

    def desired_force(self) -> np.ndarray:
        """``F0 + s (Fd - F0)`` [N]: the desired force ramped from the start's ``F0``."""
        f0 = self.force_start
        return f0 + self.s * (self.fd.value - f0)


class _Start(NamedTuple):
    """The first step's time and force: where the soft start ramps from."""

    t: float
    force: np.ndarray


class CartesianBase(Controller):
    """Shared state of a Cartesian controller: task state, gains, null-space damping, envelope.

    A subclass implements [`task_force`][hybridnn.control.cartesian.CartesianBase.task_force];
    the base maps it to torques inside the [`Envelope`][hybridnn.control.envelope.Envelope].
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
        gains: CartesianGains | None = None,
        period: float = 1e-3,
        orientation: npt.ArrayLike | None = None,
        envelope: Envelope | str = "derived",
    ) -> None:
        """Set up the controller.

        Args:
            robot: The controller's model of the arm.
            surface: The surface as the controller knows it.
            force_ref: Desired force profile [N].
            motion_ref: Desired translational path [m].
            nominal: The gravity model ``G_nominal``.
            q0: The start configuration (the gains' task inertia is taken there).
            gains: The Cartesian gains (default ``omega = 20 rad/s``, ``zeta = 1``).
            period: Control period [s].
            orientation: Desired tool rotation ``(3, 3)`` for a pose task.
            envelope: The soft start, touch cap and limits; ``"derived"``: the paper's
                controller's defaults for this arm and period
                ([`Envelope.derived`][hybridnn.control.envelope.Envelope.derived]);
                ``Envelope()``: none, the bare law.

        Raises:
            ConfigurationError: for another word than ``"derived"``, non-positive gains.
        """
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
        if isinstance(envelope, str):
            if envelope != "derived":
                raise ConfigurationError(
                    f'envelope must be an Envelope or "derived", got {envelope!r}',
                    param="envelope",
                )
            envelope = Envelope.derived(robot, self.q0, period, surface.p)
        self.use_envelope(envelope)

    def use_envelope(self, envelope: Envelope) -> None:
        """Start and bound the command as ``envelope`` says (from the next reset on).

        Raises:
            ConfigurationError: for limits that are not positive, or of the wrong size.
        """
        self.envelope = envelope
        self.limits = CommandLimits(
            self.robot.nv, self.period, envelope.torque_limit, envelope.torque_rate_limit
        )
        self.limits.start_from(envelope.held)
        self.touch = TouchCap(
            self.surface,
            self.N,
            envelope.release_rate,
            envelope.touch_speed,
            envelope.braking,
        )
        nx = self._nx
        self._normals = self.N[:, :nx]
        self._offsets = np.array([pl.normal[:nx] @ pl.point[:nx] for pl in self.surface.planes])
        self._damping = np.einsum("im,mn,in->i", self.N, self.Kd, self.N)  # D_n per plane
        self._inertia = self._damping / (2.0 * self.gains.zeta * self.gains.omega)  # Lambda_n
        self._start: _Start | None = None
        self._rated = False

    def reset_state(self) -> None:
        """A new start: the soft start, the rate limit's reference and the touch latch."""
        self._start = None
        self.limits.reset()
        self.touch.reset()

    def step(self, measurement: Measurement) -> ControlOutput:
        """One sampled step: bad samples held, evaluate (rate-limited), then advance."""
        measurement = self.guard(measurement)
        self._rated = True  # the torque-rate limit acts between sampled steps only
        try:
            out = self.evaluate(measurement)
        finally:
            self._rated = False
        if out.state_rate.size:
            self.advance(out.state_rate, self.period)
        self.limits.record(out.tau)
        armed = self.touch.armed > 0.0
        self.touch.record(measurement.force, out.force_desired, out.x)
        released = armed & (self.touch.armed == 0.0)
        if released.any():
            self.released(released, measurement.force, out.force_desired)
        out.fault = self.guard.fault
        return out

    def released(self, planes: np.ndarray, force: np.ndarray, force_desired: np.ndarray) -> None:  # noqa: B027 - optional hook
        """The touch cap let go of ``planes`` (a mask ``(p,)``): the loading is done.

        A law with a state that wound up through the approach takes over from here without
        a bump (Raibert-Craig's force integral); the base does nothing.

        Args:
            planes: Which planes were released.
            force: The measured force ``(p,)`` [N].
            force_desired: The desired force ``(p,)`` [N].
        """

    def ramp(self, t: float, force: np.ndarray) -> float:
        """The soft start's ``s`` at ``t`` (1 after it, or without one).

        The first call (after a reset) takes ``t`` and ``force`` as the start.
        """
        if self._start is None:
            self._start = _Start(t, force.copy())
        duration = self.envelope.soft_start
        if duration <= 0.0:
            return 1.0
        return soft_ramp(t - self._start.t, duration)[0]

    def _state(self, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray) -> TaskState:
        terms = self.robot.terms(q, v, check=False)
        xdot = terms.J @ v
        nx = self._nx
        s = self.ramp(t, F)
        fd, xd = self.force_ref(t), self.motion_ref(t)
        e = np.zeros(self.robot.m)  # x - xd, with the SO(3) log error in orientation rows
        ed = np.zeros(self.robot.m)
        e[:nx] = terms.x - xd.value
        ed[:nx] = xdot[:nx] - s * xd.rate
        if self.orientation is not None:
            e[3:] = orientation_error(terms.rotation, self.orientation)[0]
            ed[3:] = xdot[3:]
        start = self._start.force if self._start is not None else F
        return TaskState(terms, xdot, s * e, ed, fd, xd, s, start)

    def _null_damping(self, terms: RobotTerms, v: np.ndarray) -> np.ndarray:
        """``N^T (-D v)`` with ``N = I - J+ J``: damps the self-motion, leaves the task alone."""
        if self.robot.nv == self.robot.m:
            return np.zeros(self.robot.nv)
        J = terms.J
        N = np.eye(self.robot.nv) - np.linalg.pinv(J) @ J
        return N.T @ (-self.D_null @ v)

    def _touch_capped(
        self, f: np.ndarray, state: TaskState, F: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        """``f`` with its push into each plane within the touch cap's speed; whether it bound."""
        speed = self.envelope.touch_speed
        if speed is None:
            return f, False
        nx = self._nx
        gaps = np.maximum(self._offsets - self._normals @ state.terms.x, 0.0)
        rate = self._normals @ state.xdot[:nx]
        caps = cap_speeds(gaps, rate, F, self.touch.armed, speed, self.envelope.braking)
        if not np.any(np.isfinite(caps[0])):
            return f, False
        out = f.copy()
        out[:nx], bound = touch_limited(
            f[:nx], self._normals, F, rate, caps, self._damping, self._inertia
        )
        return out, bound

    def evaluate(self, measurement: Measurement) -> CartesianOutput:
        """The command at the current state: the law's task force, within the envelope."""
        m = measurement
        state = self._state(m.t, m.q, m.v, m.force)
        f, rate = self.task_force(state, m.force)
        f, capped = self._touch_capped(f, state, m.force)
        terms = state.terms
        G = self.nominal.terms(m.q, m.v).G
        tau = terms.J.T @ f + G + self._null_damping(terms, m.v)
        bounds = self.limits.bounds if self._rated else self.limits.unrated
        tau, cut = limit_command(tau, *bounds)
        if (cut or capped) and rate.size:  # anti-windup: no integration while the push is cut
            rate = np.zeros_like(rate)
        return CartesianOutput(
            tau=tau,
            force_desired=state.fd.value,
            x=terms.x,
            x_desired=state.xd.value,
            condition=float(np.linalg.cond(terms.J)),
            saturated=bool(cut),
            state_rate=rate,
        )

    @abstractmethod
    def task_force(self, state: TaskState, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The law: the task force ``f`` ``(m,)`` [N] and the adaptive state's rate.

        Args:
            state: The task at this step, the soft start applied to its references.
            force: The measured force per direction ``(p,)`` [N].
        """
