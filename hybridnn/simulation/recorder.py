"""A recorder for a loop of the user's own: the same ``metrics.json`` a library run writes.

A user who drives a controller from another simulator or a real arm calls
:meth:`Recorder.record` once per control step with what the loop measured and what the
controller returned; :meth:`Recorder.trajectory` gives the :class:`Trajectory` and
:meth:`Recorder.write` the run folder (``metrics.json``, ``trajectory.npz``), with the
metrics of :func:`hybridnn.simulation.metrics.compute_metrics`::

    rec = Recorder(surface, case="my_loop", window_start=1.0)
    for k in range(steps):
        out = ctrl.update(t, q, qdot, force)
        rec.record(t, q, qdot, out, force=force, position=tool)
        ...
    rec.write("out/my_loop")
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnn.control.interface import ControlOutput
from hybridnn.exceptions import ShapeError
from hybridnn.files import atomic_write_text, output_dir
from hybridnn.model.surface import PlaneSurface
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.trajectory import Trajectory


class Recorder:
    """Per-step records of a user's loop, turned into a run folder.

    Args:
        surface: The surface (its normal separates the force and position errors).
        case: The run's label.
        window_start: Where the RMS window starts [s] (``settle``).
        **meta: More JSON-able metadata stored with the run (the plant, the arm, ...).
    """

    def __init__(
        self,
        surface: PlaneSurface,
        *,
        case: str = "own_loop",
        window_start: float = 1.0,
        **meta: Any,
    ) -> None:
        self.meta: dict[str, Any] = {
            "case": case,
            "surface": surface.to_dict(),
            "window_start": float(window_start),
            "status": "ok",
            "reason": "",
            **meta,
        }
        self._rows: dict[str, list[Any]] = {}
        self._diagnostics: dict[str, list[Any]] = {}

    def record(
        self,
        t: float,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        out: ControlOutput,
        *,
        force: npt.ArrayLike,
        measured: npt.ArrayLike | None = None,
        position: npt.ArrayLike | None = None,
    ) -> None:
        """One control step.

        Args:
            t: Time [s].
            q: Configuration.
            v: Joint velocity.
            out: What the controller returned for this step.
            force: The true compressive force (the measured one if that is all there is).
            measured: The force the controller was given (default: ``force``).
            position: The tool point in the world [m] (default: the task position).

        Raises:
            ShapeError: for a non-finite time or one before the last.
        """
        t = float(t)
        times = self._rows.get("t")
        if not math.isfinite(t) or (times and t < times[-1]):
            raise ShapeError(f"time must be finite and not go back, got {t!r}", param="t")
        x = np.asarray(out.x, dtype=float)
        row = {
            "t": t,
            "q": np.asarray(q, dtype=float).copy(),
            "v": np.asarray(v, dtype=float).copy(),
            "x": x.copy(),
            "x_desired": np.asarray(out.x_desired, dtype=float).copy(),
            "position": np.resize(x, 3) if position is None else np.asarray(position, float),
            "force": np.atleast_1d(np.asarray(force, dtype=float)).copy(),
            "force_desired": np.asarray(out.force_desired, dtype=float).copy(),
            "force_measured": np.atleast_1d(
                np.asarray(force if measured is None else measured, dtype=float)
            ).copy(),
            "tau": np.asarray(out.tau, dtype=float).copy(),
            "saturated": bool(out.saturated),
        }
        if position is None and x.size == 2:
            row["position"] = np.r_[x, 0.0]
        for name, value in row.items():
            self._rows.setdefault(name, []).append(value)
        for name, value in out.diagnostics().items():
            self._diagnostics.setdefault(name, []).append(value)

    def fail(self, reason: str) -> None:
        """Mark the run failed (the loop stopped on a limit of its own), with the reason."""
        self.meta.update(status="failed", reason=reason)

    def trajectory(self) -> Trajectory:
        """The records as a :class:`Trajectory` (``duration``: the last time recorded)."""
        if not self._rows:
            raise ShapeError("nothing recorded yet")
        arrays = {k: np.array(v) for k, v in self._rows.items()}
        diag = {k: np.array(v) for k, v in self._diagnostics.items()}
        t = arrays["t"]
        meta = dict(self.meta, duration=float(t[-1]))
        if len(t) > 1:
            meta.setdefault("control_period", float(np.median(np.diff(t))))
        return Trajectory(**arrays, diagnostics=diag, meta=meta)

    def write(self, out: str | os.PathLike[str]) -> dict[str, Any]:
        """Write ``metrics.json`` and ``trajectory.npz`` into ``out``; return the metrics."""
        return write_run(self.trajectory(), output_dir(Path(out), "out"))


def write_run(traj: Trajectory, out_dir: Path, window_start: float | None = None) -> dict[str, Any]:
    """Write ``trajectory.npz`` and ``metrics.json`` of a run; return the metrics."""
    out_dir.mkdir(parents=True, exist_ok=True)
    traj.save(out_dir / "trajectory.npz")
    metrics = compute_metrics(traj, window_start=window_start)
    atomic_write_text(out_dir / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    return metrics
