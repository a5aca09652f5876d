"""Desired trajectories: a value, its rate and its second derivative at time ``t``.

Force profiles give ``(Fd, Fd', Fd'')``; motion profiles give ``(xd, xd', xd'')``
in task coordinates. Both are plain callables ``t -> Reference``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from hybridnn._checks import positive
from hybridnn.control.speed_profiles import (
    SpeedProfile,
    default_profile,
    ramped,
    speed_profile,
)
from hybridnn.exceptions import ConfigurationError


class Reference(NamedTuple):
    """A desired value and its first two time derivatives."""

    value: np.ndarray
    rate: np.ndarray
    accel: np.ndarray


class Profile(Protocol):
    """Anything that maps a time [s] to a [`Reference`][]."""

    def __call__(self, t: float) -> Reference:
        """Value, rate and acceleration at time ``t`` [s]."""
        ...


@dataclass(frozen=True)
class Sinusoid:
    """``mean + amplitude * sin(omega t + phase)`` (a constant when ``amplitude = 0``).

    The paper's time-varying force ``20 (1 - 0.5 sin t)`` is
    ``Sinusoid(mean=20, amplitude=-10, omega=1)``.

    Attributes:
        mean: Mean value (e.g. [N]).
        amplitude: Amplitude, same unit.
        omega: Angular frequency [rad/s].
        phase: Phase [rad].
    """

    mean: float
    amplitude: float = 0.0
    omega: float = 1.0
    phase: float = 0.0

    @property
    def minimum(self) -> float:
        """The smallest value the profile takes."""
        return self.mean - abs(self.amplitude)

    @property
    def maximum(self) -> float:
        """The largest value the profile takes."""
        return self.mean + abs(self.amplitude)

    @property
    def maxima(self) -> tuple[float, ...]:
        """The largest value per force direction (one)."""
        return (self.maximum,)

    def __call__(self, t: float) -> Reference:
        """Value, rate and acceleration at time ``t`` [s]."""
        if self.amplitude == 0.0:
            return _constant_reference(self.mean)
        a = self.omega * t + self.phase
        s, c = math.sin(a), math.cos(a)
        w = self.omega
        return Reference(
            np.array([self.mean + self.amplitude * s]),
            np.array([self.amplitude * w * c]),
            np.array([-self.amplitude * w * w * s]),
        )


@functools.lru_cache(maxsize=64)
def _constant_reference(value: float) -> Reference:
    """A read-only reference with zero rates (shared: constants are common)."""
    arrays = [np.array([value]), np.zeros(1), np.zeros(1)]
    for a in arrays:
        a.flags.writeable = False
    return Reference(*arrays)


def constant(value: float) -> Sinusoid:
    """A constant profile."""
    return Sinusoid(mean=float(value))


@dataclass(frozen=True)
class ExponentialApproach:
    """``start + (target - start) (1 - exp(-rate t))``: the paper's ``x2d = 0.5 (1 - e^-t)``.

    Attributes:
        start: Value at ``t = 0``.
        target: Value approached as ``t -> inf``.
        rate: Inverse time constant [1/s].
    """

    start: np.ndarray
    target: np.ndarray
    rate: float = 1.0
    _terms: tuple[np.ndarray, np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)

    def __init__(self, start: npt.ArrayLike, target: npt.ArrayLike, rate: float = 1.0) -> None:
        object.__setattr__(self, "start", np.asarray(start, dtype=float))
        object.__setattr__(self, "target", np.asarray(target, dtype=float))
        object.__setattr__(self, "rate", positive(rate, "rate"))
        d = self.target - self.start
        object.__setattr__(self, "_terms", (d, d * self.rate, -d * self.rate**2))

    def __call__(self, t: float) -> Reference:
        """Value, rate and acceleration at time ``t`` [s]."""
        e = math.exp(-self.rate * t)
        d, d_rate, d_accel = self._terms  # (target - start), times rate, times -rate^2
        return Reference(self.start + d * (1 - e), d_rate * e, d_accel * e)


@dataclass(frozen=True)
class Hold:
    """Stay at ``point``."""

    point: np.ndarray
    reference: Reference = field(init=False, repr=False)

    def __init__(self, point: npt.ArrayLike) -> None:
        """Hold ``point`` [m] with zero rate (read-only arrays, one object for every t)."""
        p = np.array(point, dtype=float)
        p.flags.writeable = False
        z = np.zeros_like(p)
        z.flags.writeable = False
        object.__setattr__(self, "point", p)
        object.__setattr__(self, "reference", Reference(p, z, z))

    def __call__(self, t: float) -> Reference:
        """The held point at any time ``t`` [s]."""
        return self.reference


@dataclass(frozen=True)
class Line:
    """Slide from ``start`` along ``direction`` at ``speed``, starting from rest.

    How the speed runs is a named profile ([`hybridnn.control.speed_profiles`][], each
    with its peak speed): ``"exponential"`` (the default of an endless line: the speed
    ramps up as ``1 - exp(-t / ramp)``, so that the desired acceleration is finite at
    ``t = 0``), ``"trapezoid"`` (the default with a ``length``: up to ``speed`` in
    ``ramp`` seconds, exactly ``speed`` until it ramps down to stop after ``length``) or
    ``"minimum-jerk"`` (the default with a ``duration``: ``speed * duration`` metres,
    peaking at 15/8 of that mean speed). [`to_point`][hybridnn.control.references.Line.to_point]
    makes a line that stops at an end point.

    Attributes:
        start: Start point [m].
        direction: Unit direction.
        speed: Speed [m/s] (a minimum-jerk move's mean speed).
        ramp: Time constant of the start (exponential), or each ramp's duration
            (trapezoid) [s].
        duration: If set, a move of length ``speed * duration`` ending at rest at
            ``t = duration`` [s].
        length: If set, the length of the line [m]: it stops at rest there.
        profile: The speed profile ([`SpeedProfile`][hybridnn.control.speed_profiles.SpeedProfile]:
            its ``name``, ``peak_speed`` and ``length``).
    """

    start: np.ndarray
    direction: np.ndarray
    speed: float
    ramp: float = 0.2
    duration: float | None = None
    length: float | None = None
    profile: SpeedProfile = field(init=False)

    def __init__(
        self,
        start: npt.ArrayLike,
        direction: npt.ArrayLike,
        speed: float,
        ramp: float = 0.2,
        duration: float | None = None,
        *,
        length: float | None = None,
        profile: str | None = None,
    ) -> None:
        """Check the line and make its speed profile.

        ``profile`` is one of [`PROFILES`][hybridnn.control.speed_profiles.PROFILES]
        (None: the default of the line's form, above).

        Raises:
            ConfigurationError: for a zero direction, both ``duration`` and ``length``, or
                values the profile does not take.
        """
        d = np.asarray(direction, dtype=float)
        norm = float(np.linalg.norm(d))
        if norm < 1e-12:
            raise ConfigurationError(f"line direction must be non-zero, got {direction!r}")
        speed = positive(speed, "speed", allow_zero=True)
        if duration is not None and length is not None:
            raise ConfigurationError(
                "a line takes a duration (its time) or a length, not both", param="length"
            )
        object.__setattr__(self, "start", np.asarray(start, dtype=float))
        object.__setattr__(self, "direction", d / norm)
        object.__setattr__(self, "speed", speed)
        object.__setattr__(self, "ramp", positive(ramp, "ramp", allow_zero=True))
        object.__setattr__(
            self, "duration", None if duration is None else positive(duration, "time")
        )
        object.__setattr__(self, "length", None if length is None else positive(length, "length"))
        object.__setattr__(self, "profile", self._profile(profile))

    def _profile(self, name: str | None) -> SpeedProfile:
        if self.duration is not None:
            length = self.speed * self.duration
            return speed_profile(
                name or default_profile(timed=True),
                length=length,
                time=self.duration,
                ramp=self.ramp,
            )
        name = name or default_profile(length=self.length is not None)
        return speed_profile(name, speed=self.speed, ramp=self.ramp, length=self.length)

    @classmethod
    def to_point(
        cls,
        start: npt.ArrayLike,
        end: npt.ArrayLike,
        time: float,
        *,
        profile: str | None = None,
        ramp: float = 0.2,
    ) -> Line:
        """A move from ``start`` to ``end`` in ``time`` seconds.

        Minimum-jerk by default; ``profile = "trapezoid"`` for one at a constant speed
        between ramps of ``ramp`` seconds.
        """
        start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
        time = positive(time, "time")
        speed = float(np.linalg.norm(end - start)) / time
        return cls(
            start,
            end - start,
            speed,
            ramp if profile == "trapezoid" else 0.0,
            time,
            profile=profile,
        )

    def __call__(self, t: float) -> Reference:
        """Value, rate and acceleration at time ``t`` [s]."""
        s, ds, dds = self.profile(t)
        d = self.direction
        return Reference(self.start + s * d, ds * d, dds * d)


@dataclass(frozen=True)
class Circle:
    """A circle in the plane spanned by ``axis1`` and ``axis2`` around ``center``.

    It starts at ``center + radius * axis1`` at rest and speeds up to one turn per
    ``period`` with the time constant ``ramp``.

    Attributes:
        center: Centre [m].
        radius: Radius [m].
        period: Time of one turn at full speed [s].
        axis1: First in-plane unit axis (toward the start point).
        axis2: Second in-plane unit axis (direction of motion at the start).
        ramp: Time constant of the start [s].
    """

    center: np.ndarray
    radius: float
    period: float
    axis1: np.ndarray
    axis2: np.ndarray
    ramp: float = 0.2

    def __init__(
        self,
        center: npt.ArrayLike,
        radius: float,
        period: float,
        axis1: npt.ArrayLike,
        axis2: npt.ArrayLike,
        ramp: float = 0.2,
    ) -> None:
        object.__setattr__(self, "center", np.asarray(center, dtype=float))
        object.__setattr__(self, "radius", positive(radius, "radius"))
        object.__setattr__(self, "period", positive(period, "period"))
        object.__setattr__(self, "axis1", np.asarray(axis1, dtype=float))
        object.__setattr__(self, "axis2", np.asarray(axis2, dtype=float))
        object.__setattr__(self, "ramp", positive(ramp, "ramp", allow_zero=True))

    def __call__(self, t: float) -> Reference:
        """Value, rate and acceleration at time ``t`` [s]."""
        phi, dphi, ddphi = ramped(t, 2 * math.pi / self.period, self.ramp)
        c, s = math.cos(phi), math.sin(phi)
        radial = c * self.axis1 + s * self.axis2
        tangent = -s * self.axis1 + c * self.axis2
        R = self.radius
        return Reference(
            self.center + R * radial,
            R * dphi * tangent,
            R * ddphi * tangent - R * dphi**2 * radial,
        )


class ForceProfiles:
    """One [`Sinusoid`][] per force direction, stacked: values ``(p,)`` [N].

    Args:
        profiles: The profile of each direction, in the contact's plane order.
    """

    def __init__(self, profiles: list[Sinusoid] | tuple[Sinusoid, ...]) -> None:
        self.profiles = tuple(profiles)

    @property
    def minimum(self) -> float:
        """The smallest value any direction takes."""
        return min(p.minimum for p in self.profiles)

    @property
    def maximum(self) -> float:
        """The largest value any direction takes."""
        return max(p.maximum for p in self.profiles)

    @property
    def maxima(self) -> tuple[float, ...]:
        """The largest value per force direction."""
        return tuple(p.maximum for p in self.profiles)

    def __call__(self, t: float) -> Reference:
        """Values, rates and accelerations of every direction at ``t`` [s]."""
        refs = [p(t) for p in self.profiles]
        return Reference(
            np.concatenate([r.value for r in refs]),
            np.concatenate([r.rate for r in refs]),
            np.concatenate([r.accel for r in refs]),
        )


def profile_maxima(profile: Profile) -> np.ndarray:
    """The largest value per direction of a force profile [N].

    Its ``maxima``, or for a callable of the user's own without them, its value at 0.
    """
    maxima = getattr(profile, "maxima", None)
    if maxima is None:
        return np.atleast_1d(np.asarray(profile(0.0).value, dtype=float)).copy()
    return np.asarray(maxima, dtype=float)
