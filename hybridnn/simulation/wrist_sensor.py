"""A simulated wrist force/torque sensor, as real ones are, and its channel to the controller.

Once per control step the sensor reads the true wrench of Eq. (1) of
[`hybridnn.model.wrist`][hybridnn.model.wrist] (the tool's weight and inertia and the
contact, at the plant's state and acceleration) through its electronics
([`WristSignal`][]): a first-order low-pass of ``bandwidth`` Hz, an offset, a drift, white
noise per axis, a range it saturates at, and now and then a bad sample (NaN). The
[`WristChannel`][] then does what the controller's side of a real cell does
([`WristCompensation`][hybridnn.control.wrist.WristCompensation]): it zeroes the sensor at
the start posture, at rest and off the surface (``zero_samples`` readings, before the
run's first step), and turns each reading into the controller's measurement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from hybridnn._checks import per_axis, positive
from hybridnn.control.interface import Measurement
from hybridnn.control.wrist import WristCompensation
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.wrist import WristMount

if TYPE_CHECKING:
    from hybridnn.simulation.plant import Contact, Plant


@dataclass(frozen=True)
class WristSignal:
    """What the sensor's electronics do to the true wrench (force first, ``(6,)`` each).

    Attributes:
        offset: Its offset [N, N m] (a number: the same on each axis).
        drift: The offset's rate [N/s, N m/s].
        noise: Standard deviation of the white noise per axis [N, N m].
        bandwidth: Cut-off of its first-order low-pass [Hz] (None: none).
        limit: Its range per axis [N, N m]: a reading saturates there (None: none).
        bad_rate: Probability that a sample comes as NaN (a dropped packet).
        seed: Seed of the noise and the bad samples.
        zero_samples: Readings averaged when the sensor is zeroed.
    """

    offset: npt.ArrayLike = 0.0
    drift: npt.ArrayLike = 0.0
    noise: npt.ArrayLike = 0.0
    bandwidth: float | None = None
    limit: npt.ArrayLike | None = None
    bad_rate: float = 0.0
    seed: int = 0
    zero_samples: int = 100

    def __post_init__(self) -> None:
        for name in ("offset", "drift", "noise"):
            per_axis(getattr(self, name), name)
        if np.any(per_axis(self.noise, "noise") < 0.0):
            raise ConfigurationError(f"noise must be >= 0, got {self.noise!r}", param="noise")
        if self.bandwidth is not None:
            positive(self.bandwidth, "bandwidth")
        if self.limit is not None and np.any(per_axis(self.limit, "range") <= 0.0):
            raise ConfigurationError(f"range must be > 0, got {self.limit!r}", param="range")
        if not 0.0 <= self.bad_rate < 1.0:
            raise ConfigurationError(
                f"bad_sample_rate must be in [0, 1), got {self.bad_rate!r}",
                param="bad_sample_rate",
            )
        if int(self.zero_samples) != self.zero_samples or self.zero_samples < 1:
            raise ConfigurationError(
                f"zero_samples must be a whole number >= 1, got {self.zero_samples!r}",
                param="zero_samples",
            )


class WristChannel:
    """The sensor on the plant and the controller's side of it, over one run.

    Args:
        mount: The true sensor and tool (the plant's).
        signal: Its electronics.
        compensation: The controller's side (its own mount, what it knows of the tool).
        period: The control period [s].
        zero: Zero the sensor at the start (else the compensation keeps its offset).
    """

    def __init__(
        self,
        mount: WristMount,
        signal: WristSignal,
        compensation: WristCompensation,
        period: float,
        *,
        zero: bool = True,
    ) -> None:
        """Ready for a run: nothing read, not zeroed."""
        self.mount, self.signal, self.compensation = mount, signal, compensation
        self.period, self.zero = positive(period, "period"), bool(zero)
        self._rng = np.random.default_rng(signal.seed)
        self._offset = per_axis(signal.offset, "offset")
        self._drift = per_axis(signal.drift, "drift")
        self._noise = per_axis(signal.noise, "noise")
        self._limit = None if signal.limit is None else per_axis(signal.limit, "range")
        bw = signal.bandwidth
        self._alpha = 1.0 if bw is None else 1.0 - math.exp(-2.0 * math.pi * bw * period)
        self._filtered: np.ndarray | None = None
        self._tau: np.ndarray | None = None  # the torque the arm holds
        self._started = False

    def held(self, tau: np.ndarray) -> None:
        """The torque the arm applies until the next step (its acceleration at the next)."""
        self._tau = tau

    def sample(self, true: np.ndarray, t: float, filtered: bool = True) -> np.ndarray:
        """The electronics: low-pass, offset and drift, noise, range, a bad sample."""
        if filtered:
            f = true if self._filtered is None else self._filtered
            self._filtered = f + self._alpha * (true - f)
            true = self._filtered
        out = true + self._offset + self._drift * t
        if np.any(self._noise):
            out = out + self._noise * self._rng.standard_normal(6)
        if self._limit is not None:
            out = np.clip(out, -self._limit, self._limit)
        if self.signal.bad_rate and self._rng.random() < self.signal.bad_rate:
            out = np.full(6, np.nan)
        return out

    def read(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray, contact: np.ndarray | None = None
    ) -> np.ndarray:
        """One raw reading at a state held long enough for the filter to settle ``(6,)``."""
        return self.sample(self.mount.reading(q, v, a, contact), 0.0, filtered=False)

    def _start(self, q: np.ndarray) -> None:
        """Zero the sensor at ``q``, at rest and off the surface, before the first step."""
        self._started = True
        if not self.zero:
            return
        rest = np.zeros(self.mount.robot.nv)
        samples = [self.read(q, rest, rest) for _ in range(self.signal.zero_samples)]
        good = [s for s in samples if np.all(np.isfinite(s))]
        self.compensation.zero(q, good or samples)

    def measure(
        self, plant: Plant, t: float, q: np.ndarray, v: np.ndarray, contact: Contact
    ) -> Measurement:
        """The controller's measurement at ``t`` (the plant at ``(q, v)`` with ``contact``)."""
        if not self._started:
            self._start(q)
        a = (
            np.zeros(plant.nv)
            if self._tau is None
            else plant.acceleration(q, v, self._tau, t, contact)
        )
        true = self.mount.reading(q, v, a, contact.wrench)
        return self.compensation.measurement(t, q, v, self.sample(true, t))
