"""Desired trajectories: a value, its rate and its second derivative at time ``t``.

Force profiles give ``(Fd, Fd', Fd'')``; motion profiles give ``(xd, xd', xd'')``
in task coordinates. Both are plain callables ``t -> Reference``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from ._checks import positive


class Reference(NamedTuple):
    """A desired value and its first two time derivatives."""

    value: np.ndarray
    rate: np.ndarray
    accel: np.ndarray


class Profile(Protocol):
    """Anything that maps a time [s] to a :class:`Reference`."""

    def __call__(self, t: float) -> Reference: ...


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

    def __call__(self, t: float) -> Reference:
        a = self.omega * t + self.phase
        s, c = math.sin(a), math.cos(a)
        w = self.omega
        return Reference(
            np.array([self.mean + self.amplitude * s]),
            np.array([self.amplitude * w * c]),
            np.array([-self.amplitude * w * w * s]),
        )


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

    def __init__(self, start: npt.ArrayLike, target: npt.ArrayLike, rate: float = 1.0) -> None:
        object.__setattr__(self, "start", np.asarray(start, dtype=float))
        object.__setattr__(self, "target", np.asarray(target, dtype=float))
        object.__setattr__(self, "rate", positive(rate, "rate"))

    def __call__(self, t: float) -> Reference:
        e = math.exp(-self.rate * t)
        d = self.target - self.start
        return Reference(self.start + d * (1 - e), d * self.rate * e, -d * self.rate**2 * e)
