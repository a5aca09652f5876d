"""What a run records, one row per control step, into arrays sized at the first step."""

from __future__ import annotations

from typing import Any

import numpy as np

from hybridnn.control.interface import Controller, ControlOutput
from hybridnn.simulation.plant import Contact
from hybridnn.simulation.trajectory import Trajectory


class StepLog:
    """Preallocated arrays, one row per control step, sized at the first step."""

    def __init__(self, steps: int) -> None:
        self.steps = steps
        #: Each sampled step's controller time [us] (NaN where not timed: continuous time).
        self.step_time_us = np.full(steps, np.nan)
        self.monitored: dict[str, float] = {}
        self.arrays: dict[str, np.ndarray] = {}
        self.diagnostics: dict[str, np.ndarray] = {}

    def _allocate(
        self,
        q: np.ndarray,
        v: np.ndarray,
        contact: Contact,
        out: ControlOutput,
        diag: dict[str, Any],
        monitored: dict[str, float],
    ) -> None:
        n = self.steps

        def rows(x: Any, dtype: type = float) -> np.ndarray:
            return np.zeros((n, *np.shape(x)), dtype=dtype)

        self.arrays = {
            "t": np.zeros(n),
            "q": rows(q),
            "v": rows(v),
            "x": rows(out.x),
            "x_desired": rows(out.x_desired),
            "position": rows(contact.position),
            "force": rows(contact.force),
            "force_desired": rows(out.force_desired),
            "force_measured": rows(contact.force),
            "tau": rows(out.tau),
            "saturated": rows(False, bool),
        }
        self.diagnostics = {k: rows(x) for k, x in diag.items()}
        self.diagnostics.update({k: np.full(n, np.nan) for k in monitored})

    def record(
        self,
        k: int,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        contact: Contact,
        measured: np.ndarray,
        out: ControlOutput,
        ctrl: Controller,
    ) -> None:
        """Row ``k``: the state, the contact, the measurement, the command, its diagnostics."""
        diag = out.diagnostics()
        self.monitored = ctrl.monitor()
        if not self.arrays:
            self._allocate(q, v, contact, out, diag, self.monitored)
        a = self.arrays
        a["t"][k] = t
        a["q"][k] = q
        a["v"][k] = v
        a["x"][k] = out.x
        a["x_desired"][k] = out.x_desired
        a["position"][k] = contact.position
        a["force"][k] = contact.force
        a["force_desired"][k] = out.force_desired
        a["force_measured"][k] = measured
        a["tau"][k] = out.tau
        a["saturated"][k] = out.saturated
        d = self.diagnostics
        for name, value in diag.items():
            d[name][k] = value
        for name, value in self.monitored.items():
            d[name][k] = value

    def trajectory(self, steps: int, nq: int, nv: int, p: int) -> Trajectory:
        """The first ``steps`` rows as a trajectory (an empty one if none was recorded)."""
        if not self.arrays:  # no step was taken (interrupted at once)
            return Trajectory.empty(nq, nv, p)
        arrays: dict[str, Any] = {k: v[:steps] for k, v in self.arrays.items()}
        diagnostics = {k: v[:steps] for k, v in self.diagnostics.items()}
        if np.isfinite(self.step_time_us[:steps]).any():
            diagnostics["step_time_us"] = self.step_time_us[:steps]
        return Trajectory(**arrays, diagnostics=diagnostics)
