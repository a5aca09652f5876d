"""How long each control step takes, and a loop that keeps the tail short.

A torque-controlled arm gives the controller one period; a late command is dropped (the
last one reused) and a few in a row stop the arm. What trips it is the tail, not the
median: [`StepTimer`][] times each step of a loop of one's own, and [`steady_loop`][] is
the recipe measured in ``benchmarks/tail.py``: the garbage collector's work done before
the loop and kept out of it (``gc.collect``, ``gc.freeze``, ``gc.disable``), given back
after.

    with steady_loop(), StepTimer() as timer:
        for k in range(steps):
            with timer:
                out = ctrl.step(measurement)
    timer.summary()  # p50, p99, p99.9, max [us], steps over 300 us and over 1 ms
"""

from __future__ import annotations

import contextlib
import gc
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

#: The tail counted in a summary: steps longer than these [us].
SLOW_US = (300.0, 1000.0)


def step_summary(times_us: np.ndarray) -> dict[str, Any]:
    """p50, p99, p99.9 and max of step times [us], and how many exceed each of ``SLOW_US``."""
    t = np.asarray(times_us, dtype=float)
    t = t[np.isfinite(t)]
    if not t.size:
        return {"steps": 0}
    p50, p99, p999 = np.percentile(t, [50.0, 99.0, 99.9])
    out: dict[str, Any] = {
        "steps": int(t.size),
        "p50_us": float(p50),
        "p99_us": float(p99),
        "p999_us": float(p999),
        "max_us": float(t.max()),
    }
    for slow in SLOW_US:
        out[f"over_{slow:g}_us"] = int(np.count_nonzero(t > slow))
    return out


class StepTimer:
    """Wall time of each ``with timer:`` block, in microseconds.

    Attributes:
        times_us: One entry per timed block.
    """

    def __init__(self) -> None:
        """An empty timer."""
        self.times_us: list[float] = []
        self._t0 = 0

    def __enter__(self) -> StepTimer:
        self._t0 = time.perf_counter_ns()
        return self

    def __exit__(self, *exc: object) -> None:
        self.times_us.append(1e-3 * (time.perf_counter_ns() - self._t0))

    def summary(self) -> dict[str, Any]:
        """[`step_summary`][] of the blocks timed so far."""
        return step_summary(np.asarray(self.times_us))


@contextlib.contextmanager
def steady_loop() -> Iterator[None]:
    """Keep the garbage collector out of a real-time loop, and give it back afterwards.

    Before the loop: a full collection, then ``gc.freeze()`` (what start-up allocated is
    never scanned again) and ``gc.disable()``; after: ``gc.enable()``, ``gc.unfreeze()``. A
    step of the library allocates only short-lived arrays, freed by reference counting,
    so nothing accumulates while the collector is off.
    """
    was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()
        gc.unfreeze()
