"""What every controller is: a measurement in, a command out, and an adaptive state.

The simulator ([`simulate`][hybridnn.simulation.loop.simulate]), a user's own loop on another
simulator and a real arm's 1 kHz loop all drive a controller through this interface
alone:

- [`Measurement`][]: what the controller receives at a control step;
- [`ControlOutput`][]: what it returns (the fields every controller has, plus
  [`ControlOutput.diagnostics`][] for controller-specific per-step values);
- [`Controller`][]: [`step`][hybridnn.control.interface.Controller.step] (sampled use: compute the
  command, then advance the adaptive state by one control period) and, for continuous-time
  integration, [`evaluate`][hybridnn.control.interface.Controller.evaluate] (the command and the
  *rate* of the adaptive state, nothing changed),
  [`get_state`][hybridnn.control.interface.Controller.get_state],
  [`set_state`][hybridnn.control.interface.Controller.set_state] and
  [`advance`][hybridnn.control.interface.Controller.advance]. The controller owns its adaptive state
  (network weights, a force integral): an outside integrator reads it, evaluates trial states and
  hands the combined rate back to [`advance`][hybridnn.control.interface.Controller.advance], which
  applies the state's own constraints (a norm bound, a clamp).

Sign conventions (the same for every controller and plant of the package):

- each contact has a unit normal that points *into* the surface: the direction in
  which the tool pushes;
- ``force[i]`` is the compressive contact force along normal ``i`` [N]: positive when the
  tool presses into the surface, zero in free space (a push-only contact is never
  negative);
- ``wrench``, where a 6-axis sensor gives one, is the wrench the tool exerts on the
  environment at the tool point, in world-aligned axes, force first: ``(fx, fy, fz,
  mx, my, mz)`` [N, N m]; then ``force[i] = normal_i . wrench[:3]``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from hybridnn._checks import positive, vector
from hybridnn.control.guard import SampleGuard
from hybridnn.exceptions import ShapeError

_EMPTY = np.zeros(0)


class Measurement(NamedTuple):
    """What a controller receives at one control step (see the module's sign conventions).

    Attributes:
        t: Time [s].
        q: Measured configuration ``(nq,)``.
        v: Measured joint velocity ``(nv,)`` [rad/s].
        force: Compressive contact force along each force direction ``(p,)`` [N].
        wrench: Contact wrench at the tool ``(6,)`` [N, N m], or None without a 6-axis sensor.
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    force: np.ndarray
    wrench: np.ndarray | None = None


@dataclass(slots=True)
class ControlOutput:
    """What one control step computed: the fields every controller has.

    Attributes:
        tau: Joint torques ``(nv,)`` [N m].
        force_desired: Desired force along each force direction ``(p,)`` [N].
        x: Translational task position [m], ``(2,)`` planar or ``(3,)``.
        x_desired: Its desired value [m].
        saturated: Whether a torque hit its limit.
        fault: Why the controller asks to stop (its sensor's samples bad too long), or
            empty; a run stops on it, naming it.
        state_rate: Rate of the controller's adaptive state (see
            [`Controller.get_state`][]), empty for a controller without one.
    """

    tau: np.ndarray
    force_desired: np.ndarray
    x: np.ndarray
    x_desired: np.ndarray
    saturated: bool = False
    state_rate: np.ndarray = field(default_factory=lambda: _EMPTY)
    fault: str = ""

    def diagnostics(self) -> dict[str, float | np.ndarray]:
        """Controller-specific per-step values that a run records (none here)."""
        return {}


class Controller(ABC):
    """A torque controller for an arm in contact, driven one measurement at a time.

    A subclass calls ``super().__init__`` with its sizes and period and implements
    [`evaluate`][hybridnn.control.interface.Controller.evaluate]; one with an adaptive state also
    overrides [`get_state`][hybridnn.control.interface.Controller.get_state],
    [`set_state`][hybridnn.control.interface.Controller.set_state] and
    [`reset_state`][hybridnn.control.interface.Controller.reset_state] (and
    [`constrain_state`][hybridnn.control.interface.Controller.constrain_state] if the state has
    bounds).

    Attributes:
        name: A short label for runs and tables.
        nq: Configuration size.
        nv: Number of joints.
        p: Number of force directions.
        period: Control period [s]: [`step`][hybridnn.control.interface.Controller.step] advances
            the adaptive state by it.
        sampled_only: True if the controller keeps a discrete-time state (a filter) that
            only [`step`][hybridnn.control.interface.Controller.step] updates, so it cannot be
            integrated in continuous time.
    """

    name: str = "controller"
    sampled_only: bool = False

    def __init__(self, nq: int, nv: int, p: int, period: float) -> None:
        """Store the sizes and the control period.

        Raises:
            ConfigurationError: for a non-positive period.
        """
        self.nq, self.nv, self.p = int(nq), int(nv), int(p)
        self.period = positive(period, "period")
        self._last_t = -math.inf
        #: Keeps bad samples from the law in `step` (NaN always; a range if given).
        self.guard = SampleGuard()

    # ------------------------------------------------------------------ steps
    @abstractmethod
    def evaluate(self, measurement: Measurement) -> ControlOutput:
        """The command and the adaptive state's rate at the current state; nothing changes."""

    def step(self, measurement: Measurement) -> ControlOutput:
        """One sampled control step: `evaluate`, then the state advanced by a period.

        A bad sample (a NaN, a reading at the sensor's range) is replaced by the last good
        one first ([`guard`][hybridnn.control.guard.SampleGuard]); the output carries a
        ``fault`` after too many in a row.
        """
        measurement = self.guard(measurement)
        out = self.evaluate(measurement)
        if out.state_rate.size:
            self.advance(out.state_rate, self.period)
        out.fault = self.guard.fault
        return out

    def update(
        self, t: float, q: npt.ArrayLike, v: npt.ArrayLike, force: npt.ArrayLike
    ) -> ControlOutput:
        """`step` from plain arrays, checked (the entry point for a user's own loop).

        Args:
            t: Time [s].
            q: Measured configuration ``(nq,)``.
            v: Measured joint velocity ``(nv,)``.
            force: Measured compressive contact force ``(p,)`` [N] (a scalar if ``p = 1``).

        Raises:
            ShapeError: for inputs of the wrong shape or with NaN, or a time before the
                last step's ([`reset`][hybridnn.control.interface.Controller.reset] starts the clock
                again).
        """
        m = self.measurement(t, q, v, force)
        if m.t < self._last_t:
            raise ShapeError(f"time went back: {m.t:g} s after {self._last_t:g} s", param="t")
        out = self.step(m)
        self._last_t = m.t
        return out

    def measurement(
        self,
        t: float,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        force: npt.ArrayLike,
        wrench: npt.ArrayLike | None = None,
    ) -> Measurement:
        """A checked [`Measurement`][] of this controller's sizes.

        Raises:
            ShapeError: for inputs of the wrong shape, with NaN, or a non-finite time.
        """
        t = float(t)
        if not math.isfinite(t):
            raise ShapeError(f"time must be finite, got {t!r}")
        w = None if wrench is None else vector(wrench, 6, "wrench")
        return Measurement(
            t,
            vector(q, self.nq, "q"),
            vector(v, self.nv, "v"),
            vector(force, self.p, "force"),
            w,
        )

    def warm_up(self, q: npt.ArrayLike) -> None:
        """One whole step at ``q`` at rest, then the state put back: nothing changes.

        The first call of a process builds the compiled kernels of the step, or loads them
        from the cache (about 0.4 s; some 20 s the first time after an install), and each
        part of a step pays once for its first call: call this before a real-time loop, so
        that its first period does not (measured on the panda: 5 ms for a first step that
        only an ``evaluate`` had warmed). The adaptive state is restored and the step's own
        state (the last command, the force integral, the touch latch) reset.

        Raises:
            ShapeError: for a configuration of the wrong shape.
        """
        state = self.get_state()
        m = self.measurement(0.0, q, np.zeros(self.nv), np.zeros(self.p))
        out = self.step(m)
        if out.state_rate.size:
            self.evaluate(m)  # the continuous-time path too
        self.reset_state()
        self.set_state(state)

    def reset(self) -> None:
        """Back to the initial adaptive state, with the clock of `update` restarted."""
        self._last_t = -math.inf
        self.guard.reset()
        self.reset_state()

    def reset_state(self) -> None:  # noqa: B027 - optional hook, a no-op without adaptive state
        """Back to the initial adaptive state (a subclass with one overrides this)."""

    # ------------------------------------------------------------------ adaptive state
    def get_state(self) -> np.ndarray:
        """A copy of the adaptive state as a flat vector (empty without one)."""
        return _EMPTY

    def set_state(self, state: np.ndarray) -> None:
        """Replace the adaptive state by a flat vector of `get_state`'s size.

        No constraint is applied: an integrator sets trial states with it.

        Raises:
            ShapeError: for a vector of the wrong size.
        """
        if np.asarray(state).size:
            raise ShapeError(f"{self.name} has no adaptive state, got {np.size(state)} values")

    def constrain_state(self) -> None:  # noqa: B027 - optional hook
        """Apply the adaptive state's own constraints (bounds, clamps) after a step."""

    def advance(self, rate: np.ndarray, dt: float) -> None:
        """The owner's integration step: ``state += dt * rate``, then the constraints."""
        self.set_state(self.get_state() + dt * rate)
        self.constrain_state()

    def monitor(self) -> dict[str, float]:
        """Norms of the adaptive state, recorded each step and bounded by the run's limits."""
        return {}

    def learned(self) -> dict[str, Any]:
        """What the controller has learned, JSON-able, for a later run to start from.

        A run stores it with its trajectory and writes it as ``weights.json`` (empty: a
        controller that learns nothing).
        """
        return {}
