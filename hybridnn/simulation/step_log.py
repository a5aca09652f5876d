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
        #: Rows written by `fill` (a compiled loop's), for a run interrupted between calls.
        self.filled = 0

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

    def fill(
        self,
        start: int,
        rows: dict[str, np.ndarray],
        diagnostics: dict[str, np.ndarray],
        monitored: dict[str, np.ndarray],
        step_time_us: np.ndarray,
    ) -> None:
        """Rows ``start`` on at once (a compiled loop's): `record`'s arrays, by name.

        ``diagnostics``: the controller's per step; ``monitored``: its monitored values per
        step (their last row becomes ``monitored``), recorded with the diagnostics.
        """
        n = step_time_us.size
        both = {**diagnostics, **monitored}
        if not self.arrays:
            n_all = self.steps
            self.arrays = {k: np.zeros((n_all, *r.shape[1:]), r.dtype) for k, r in rows.items()}
            self.diagnostics = {k: np.zeros((n_all, *d.shape[1:])) for k, d in both.items()}
        for name, r in rows.items():
            self.arrays[name][start : start + n] = r
        for name, d in both.items():
            self.diagnostics[name][start : start + n] = d
        self.monitored = {k: float(d[-1]) for k, d in monitored.items()}
        self.step_time_us[start : start + n] = step_time_us
        self.filled = start + n

    def trajectory(self, steps: int, nq: int, nv: int, p: int) -> Trajectory:
        """The first ``steps`` rows as a trajectory (an empty one if none was recorded)."""
        if not self.arrays:  # no step was taken (interrupted at once)
            return Trajectory.empty(nq, nv, p)
        arrays: dict[str, Any] = {k: v[:steps] for k, v in self.arrays.items()}
        diagnostics = {k: v[:steps] for k, v in self.diagnostics.items()}
        if np.isfinite(self.step_time_us[:steps]).any():
            diagnostics["step_time_us"] = self.step_time_us[:steps]
        return Trajectory(**arrays, diagnostics=diagnostics)
