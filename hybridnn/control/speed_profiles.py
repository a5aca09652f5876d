"""Speed profiles: how far along its path a desired motion is at time ``t``.

A profile gives the distance ``s(t)`` [m] (or the angle, for a circle) and its first two
derivatives; a path maps it to ``xd`` (a [`Line`][hybridnn.control.references.Line]:
``xd = start + s(t) d``). Each starts at rest at ``t = 0``. With ``v`` the set speed,
``tau`` the ramp, ``L`` the length and ``T`` the time:

- ``"exponential"``: ``s' = v (1 - exp(-t / tau))``; the speed approaches ``v`` (99.3 %
  at ``5 tau``) and never reaches it; peak acceleration ``v / tau`` at ``t = 0``; it
  never stops. The circle's and the surface path's start as well.
- ``"trapezoid"``: ``s' = v (3 u^2 - 2 u^3)``, ``u = t / tau``, up to ``tau``, then
  exactly ``v``, then down the same way to rest after ``L`` at ``T = L / v + tau``
  (endless without ``L``); peak speed ``v`` exactly, from ``tau`` to ``T - tau``; peak
  acceleration ``1.5 v / tau`` at ``tau / 2``, continuous (zero at each ramp's ends).
- ``"minimum-jerk"``: ``s = L (10 u^3 - 15 u^4 + 6 u^5)``, ``u = t / T``: at rest at
  both ends; peak speed ``15 L / (8 T)`` at ``T / 2`` (1.875 times the mean speed), peak
  acceleration ``10 L / (sqrt(3) T^2)``.

Past its end a profile holds ``s = L`` at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hybridnn._checks import positive
from hybridnn.exceptions import ConfigurationError

#: The speed profiles of a line ([`speed_profile`][hybridnn.control.speed_profiles.speed_profile]).
PROFILES = ("exponential", "trapezoid", "minimum-jerk")
#: The profile a line takes when none is named, by what it is given: a speed alone (it
#: never stops), a speed and a length, or a length and a time (an end point and a time).
DEFAULT_PROFILES = {"endless": "exponential", "length": "trapezoid", "time": "minimum-jerk"}


def default_profile(*, length: bool = False, timed: bool = False) -> str:
    """The profile of a line given a length, a time, or neither ([`DEFAULT_PROFILES`][])."""
    return DEFAULT_PROFILES["time" if timed else "length" if length else "endless"]


def ramped(t: float, rate: float, ramp: float) -> tuple[float, float, float]:
    """``s = rate (t - ramp (1 - exp(-t / ramp)))``: starts at rest, reaches ``rate``."""
    if ramp <= 0.0:
        return rate * t, rate, 0.0
    e = math.exp(-t / ramp)
    return rate * (t - ramp * (1.0 - e)), rate * (1.0 - e), rate / ramp * e


@dataclass(frozen=True)
class ExponentialRamp:
    """``s' = speed (1 - exp(-t / ramp))``, endless.

    Attributes:
        speed: The speed approached [m/s].
        ramp: The time constant [s] (0: the speed from ``t = 0``).
    """

    speed: float
    ramp: float

    name = "exponential"
    length = None

    @property
    def peak_speed(self) -> float:
        """The highest speed [m/s] (approached, never exceeded)."""
        return self.speed

    def __call__(self, t: float) -> tuple[float, float, float]:
        """``(s, s', s'')`` at ``t`` [s]."""
        return ramped(max(t, 0.0), self.speed, self.ramp)


def _up(t: float, speed: float, ramp: float) -> tuple[float, float, float]:
    """The trapezoid's ramp from rest, ``s' = speed (3 u^2 - 2 u^3)``, ``u = t / ramp``."""
    u = t / ramp
    return (
        speed * ramp * (u**3 - 0.5 * u**4),
        speed * (3.0 * u**2 - 2.0 * u**3),
        speed / ramp * (6.0 * u - 6.0 * u**2),
    )


@dataclass(frozen=True)
class Trapezoid:
    """Up to ``speed`` in ``ramp`` seconds, at ``speed``, and down to rest after ``length``.

    Attributes:
        speed: The speed between the ramps [m/s].
        ramp: The duration of each ramp [s] (0: the speed jumps).
        length: The distance covered [m]; None: endless, at ``speed`` after the ramp.

    Raises:
        ConfigurationError: for a length shorter than its two ramps take (``speed ramp``).
    """

    speed: float
    ramp: float
    length: float | None = None

    name = "trapezoid"

    def __post_init__(self) -> None:
        """Check the length against the ramps."""
        positive(self.speed, "speed")
        positive(self.ramp, "ramp", allow_zero=True)
        if self.length is not None and positive(self.length, "length") < self.speed * self.ramp:
            raise ConfigurationError(
                f"length {self.length:g} m is shorter than the two ramps take at {self.speed:g} "
                f"m/s ({self.speed * self.ramp:g} m = speed x ramp): lower the speed, "
                "shorten the ramp or lengthen the line",
                param="length",
            )

    @property
    def peak_speed(self) -> float:
        """The highest speed [m/s]: the set speed, exactly."""
        return self.speed

    @property
    def end_time(self) -> float | None:
        """When it stops [s]: ``length / speed + ramp`` (None: never)."""
        return None if self.length is None else self.length / self.speed + self.ramp

    def __call__(self, t: float) -> tuple[float, float, float]:
        """``(s, s', s'')`` at ``t`` [s]."""
        v, tau, end = self.speed, self.ramp, self.end_time
        t = max(t, 0.0)
        if end is not None and t >= end:
            return float(self.length or 0.0), 0.0, 0.0
        if end is not None and t > end - tau:  # the ramp down: the ramp up, mirrored
            s, ds, dds = _up(end - t, v, tau)
            return float(self.length or 0.0) - s, ds, -dds
        if t < tau:
            return _up(t, v, tau)
        return v * (t - 0.5 * tau), v, 0.0


@dataclass(frozen=True)
class MinimumJerk:
    """``s = length (10 u^3 - 15 u^4 + 6 u^5)``, ``u = t / time``: at rest at both ends.

    Attributes:
        length: The distance covered [m].
        time: When it stops [s].
    """

    length: float
    time: float

    name = "minimum-jerk"

    def __post_init__(self) -> None:
        """Check the time."""
        positive(self.time, "time")

    @property
    def peak_speed(self) -> float:
        """The highest speed [m/s]: ``15 length / (8 time)``, at ``time / 2``."""
        return 15.0 * self.length / (8.0 * self.time)

    @property
    def end_time(self) -> float:
        """When it stops [s]."""
        return self.time

    def __call__(self, t: float) -> tuple[float, float, float]:
        """``(s, s', s'')`` at ``t`` [s]."""
        T, L = self.time, self.length
        u = min(max(t / T, 0.0), 1.0)
        if u >= 1.0:
            return L, 0.0, 0.0
        return (
            L * (10 * u**3 - 15 * u**4 + 6 * u**5),
            L / T * (30 * u**2 - 60 * u**3 + 30 * u**4),
            L / T**2 * (60 * u - 180 * u**2 + 120 * u**3),
        )


SpeedProfile = ExponentialRamp | Trapezoid | MinimumJerk


def speed_profile(
    name: str,
    *,
    speed: float | None = None,
    ramp: float = 0.0,
    length: float | None = None,
    time: float | None = None,
) -> SpeedProfile:
    """The profile ``name`` (one of [`PROFILES`][hybridnn.control.speed_profiles.PROFILES]).

    ``"exponential"`` takes ``speed`` and ``ramp`` (no length: it never stops);
    ``"trapezoid"`` takes ``speed``, ``ramp`` and a ``length`` or none, or a ``length``
    and a ``time`` (then ``speed = length / (time - ramp)``); ``"minimum-jerk"`` takes
    ``length`` and ``time``, or ``length`` and a peak ``speed`` (then
    ``time = 15 length / (8 speed)``).

    Raises:
        ConfigurationError: for an unknown name, or values the profile does not take.
    """
    if name not in PROFILES:
        raise ConfigurationError(
            f"profile must be one of {', '.join(PROFILES)}, got {name!r}", param="profile"
        )
    return _BUILDERS[name](speed, ramp, length, time)


def _exponential(
    speed: float | None, ramp: float, length: float | None, time: float | None
) -> SpeedProfile:
    if length is not None or time is not None or speed is None:
        raise ConfigurationError(
            "an exponential ramp takes a speed and never reaches it exactly nor stops: "
            'for a line of a given length use "trapezoid" (its speed exact after the '
            'ramp) or "minimum-jerk"',
            param="profile",
        )
    return ExponentialRamp(positive(speed, "speed", allow_zero=True), ramp)


def _trapezoid(
    speed: float | None, ramp: float, length: float | None, time: float | None
) -> SpeedProfile:
    if speed is None and length is not None and time is not None:
        if positive(time, "time") <= 2.0 * ramp:
            raise ConfigurationError(
                f"time {time:g} s leaves no time between the two ramps of {ramp:g} s "
                "(time > 2 ramp)",
                param="time",
            )
        speed = length / (time - ramp)
    if speed is None:
        raise ConfigurationError("a trapezoid needs a speed, or a length and a time")
    return Trapezoid(speed, ramp, length)


def _minimum_jerk(
    speed: float | None, ramp: float, length: float | None, time: float | None
) -> SpeedProfile:
    if length is not None and time is not None and speed is None:
        return MinimumJerk(length, time)
    if length is not None and speed is not None and time is None:
        return MinimumJerk(length, 15.0 * length / (8.0 * positive(speed, "speed")))
    raise ConfigurationError(
        "a minimum-jerk move needs a length and either a time or a peak speed", param="profile"
    )


_BUILDERS = {"exponential": _exponential, "trapezoid": _trapezoid, "minimum-jerk": _minimum_jerk}
