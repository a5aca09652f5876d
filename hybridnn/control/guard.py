"""Bad sensor samples kept from the torque: a NaN, or a reading at the sensor's range.

A force/torque sensor gives the odd bad sample: a NaN from a dropped packet, a reading
stuck at its range when it saturates. Fed to the law, a NaN becomes a NaN torque and a
saturated reading a wrong one. [`SampleGuard`][] rejects such a sample and gives the
controller the last good one instead (the command holds); after ``max_bad`` in a row the
step carries a fault, and a run stops on it, naming it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from hybridnn._checks import positive
from hybridnn.exceptions import ConfigurationError

if TYPE_CHECKING:
    from hybridnn.control.interface import Measurement

#: Bad samples in a row after which a step carries a fault (10 ms at 1 kHz).
MAX_BAD_SAMPLES = 10


class SampleGuard:
    """Rejects a measurement with a NaN or a value at or beyond ``limit``; holds the last good.

    Attributes:
        limit: The sensor's range [N] (per axis), or None: only NaN is rejected.
        max_bad: Bad samples in a row that make [`fault`][] non-empty.
        bad: Bad samples in a row so far.
        rejected: Bad samples since the last reset.
    """

    def __init__(self, limit: float | None = None, max_bad: int = MAX_BAD_SAMPLES) -> None:
        """A guard of range ``limit`` (None: NaN only).

        Raises:
            ConfigurationError: for a range that is not positive, or ``max_bad < 1``.
        """
        self.limit = None if limit is None else positive(limit, "sensor_range")
        if int(max_bad) != max_bad or max_bad < 1:
            raise ConfigurationError(
                f"max_bad_samples must be a whole number >= 1, got {max_bad!r}",
                param="max_bad_samples",
            )
        self.max_bad = int(max_bad)
        self.reset()

    def reset(self) -> None:
        """Forget the last good sample and the counts."""
        self._good: Measurement | None = None
        self.bad = 0
        self.rejected = 0

    def is_bad(self, m: Measurement) -> bool:
        """Whether ``m`` holds a NaN, or a value at or beyond the range."""
        values = m.force.tolist()  # a short list: cheaper than NumPy's reductions
        if m.wrench is not None:
            values += m.wrench[:3].tolist()
        if not math.isfinite(sum(values)):
            return True
        return self.limit is not None and max(map(abs, values)) >= self.limit

    def __call__(self, m: Measurement) -> Measurement:
        """``m``, or, for a bad sample, the last good one's force and wrench at ``m``'s state."""
        if not self.is_bad(m):
            self._good, self.bad = m, 0
            return m
        self.bad += 1
        self.rejected += 1
        good = self._good
        force = np.zeros_like(m.force) if good is None else good.force
        wrench = None if m.wrench is None else (np.zeros(6) if good is None else good.wrench)
        return m._replace(force=force, wrench=wrench)

    @property
    def fault(self) -> str:
        """Why the controller should stop (``max_bad`` bad samples in a row), else empty."""
        if self.bad < self.max_bad:
            return ""
        what = "NaN" if self.limit is None else f"NaN or at the sensor's range {self.limit:g} N"
        return f"{self.bad} bad force samples in a row ({what}): the sensor is not to be trusted"
