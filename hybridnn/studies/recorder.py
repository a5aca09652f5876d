"""A recorder for a loop of the user's own: the same run folder a library run writes.

A user who drives a controller from another simulator or a real arm calls
[`Recorder.record`][] once per control step with what the loop measured and what the
controller returned; [`Recorder.trajectory`][] gives the [`Trajectory`][] and
[`Recorder.write`][] the run folder (``metrics.json``, ``trajectory.npz`` and the
figures of ``hybridnn run``), with the metrics of
[`hybridnn.simulation.metrics.compute_metrics`][hybridnn.simulation.metrics.compute_metrics]::

    rec = Recorder(ctrl, case="my_loop", window_start=1.0)
    for k in range(steps):
        out = ctrl.update(t, q, qdot, force)
        rec.record(t, q, qdot, out, force=force, position=tool)
        ...
    rec.write("out/my_loop")

Given the controller, the recorder holds the loop to what a run is held to: the arm's
effort limits and joint ranges (from its URDF, each joint in its own coordinate: a
continuous joint has no range) and the force bound (``FORCE_BOUND`` times the largest
desired force); a record beyond any of them is ``failed``, never ``ok``; a loop that stops
on a limit of its own says so with [`Recorder.stop`][]. It
records the controller's [`monitor`][hybridnn.control.interface.Controller.monitor] (the weight
norms) and stores the arm and the surface, so ``hybridnn view`` draws the output.
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnn.control.hybrid import HybridController
from hybridnn.control.interface import Controller, ControlOutput
from hybridnn.exceptions import ShapeError
from hybridnn.files import output_dir
from hybridnn.model.surface import Planes, PlaneSurface
from hybridnn.simulation.limits import arm_limits, derived_max_force
from hybridnn.simulation.run_folder import write_run
from hybridnn.simulation.trajectory import Trajectory


class Recorder:
    """Per-step records of a user's loop, turned into a run folder.

    Args:
        source: The controller the loop drives (a [`HybridController`][]: its surface,
            arm, limits and force bound are taken from it, its
            [`monitor`][hybridnn.control.interface.Controller.monitor] recorded), or just the
            surface (nothing is bounded then but what ``**meta`` gives).
        case: The run's label.
        window_start: Where the RMS window starts [s] (``settle``).
        max_force: The force bound per direction [N] (default with a controller:
            ``FORCE_BOUND`` times the largest desired force; None: none).
        **meta: More JSON-able metadata stored with the run (the plant, ...); an
            ``effort_limits`` or ``robot`` given here overrides the controller's.
    """

    def __init__(
        self,
        source: Controller | PlaneSurface | Planes,
        *,
        case: str = "own_loop",
        window_start: float = 1.0,
        max_force: npt.ArrayLike | str | None = "derived",
        **meta: Any,
    ) -> None:
        self.controller = source if isinstance(source, Controller) else None
        self._nq = source.robot.nq if isinstance(source, HybridController) else None
        surface = source.surface if isinstance(source, HybridController) else source
        if not isinstance(surface, PlaneSurface | Planes):
            raise ShapeError(
                f"Recorder takes a HybridController or a surface, got {type(source).__name__}",
                param="source",
            )
        self.meta: dict[str, Any] = {
            "case": case,
            "surface": surface.to_dict(),
            "window_start": float(window_start),
            "status": "ok",
            "reason": "",
        }
        if isinstance(source, HybridController):
            arm = source.robot
            self.meta.update(arm_limits(arm), robot=arm.spec() if arm.source else None)
            if max_force == "derived":
                self.meta["max_force"] = list(derived_max_force(source.force_ref))
        if max_force is not None and not isinstance(max_force, str):
            self.meta["max_force"] = np.atleast_1d(np.asarray(max_force, float)).tolist()
        self.meta.update(meta)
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
        step_time: float | None = None,
    ) -> None:
        """One control step (every array is copied: a loop may reuse its buffers).

        Args:
            t: Time [s].
            q: Configuration.
            v: Joint velocity.
            out: What the controller returned for this step.
            force: The true compressive force (the measured one if that is all there is).
            measured: The force the controller was given (default: ``force``).
            position: The tool point in the world [m] (default: the task position).
            step_time: How long the controller's step took [s] (a
                [`StepTimer`][hybridnn.control.timing.StepTimer]'s last entry is in us);
                ``metrics.json`` then gives the tail (``step_time``).

        Raises:
            ShapeError: for a non-finite time or one before the last, or a ``q`` that is not
                the arm's configuration (a continuous joint takes its cosine and sine).
        """
        t = float(t)
        times = self._rows.get("t")
        if not math.isfinite(t) or (times and t < times[-1]):
            raise ShapeError(f"time must be finite and not go back, got {t!r}", param="t")
        if self._nq is not None and np.shape(q) != (self._nq,):
            raise ShapeError(
                f"expected q of shape ({self._nq},) (the arm's configuration: a continuous "
                f"joint takes its cosine and sine), got {np.shape(q)}",
                param="q",
            )
        x = np.array(out.x, dtype=float)
        if position is None:
            point = np.r_[x, 0.0] if x.size == 2 else np.resize(x, 3)
        else:
            point = np.array(position, dtype=float)
        row = {
            "t": t,
            "q": np.array(q, dtype=float),
            "v": np.array(v, dtype=float),
            "x": x,
            "x_desired": np.array(out.x_desired, dtype=float),
            "position": point,
            "force": np.atleast_1d(np.array(force, dtype=float)),
            "force_desired": np.array(out.force_desired, dtype=float),
            "force_measured": np.atleast_1d(
                np.array(force if measured is None else measured, dtype=float)
            ),
            "tau": np.array(out.tau, dtype=float),
            "saturated": bool(out.saturated),
        }
        for name, value in row.items():
            self._rows.setdefault(name, []).append(value)
        diag: dict[str, Any] = dict(out.diagnostics())
        if self.controller is not None:
            diag.update(self.controller.monitor())
        diag["step_time_us"] = math.nan if step_time is None else 1e6 * float(step_time)
        for name, value in diag.items():
            self._diagnostics.setdefault(name, []).append(value)

    def stop(self, reason: str) -> None:
        """Mark the run failed: the loop stopped on a limit of its own (named in ``reason``).

        A run the loop stops is ``failed`` with this reason, whatever its records show.
        """
        self.meta.update(status="failed", reason=str(reason))

    def fail(self, reason: str) -> None:
        """Deprecated: [`stop`][hybridnn.studies.recorder.Recorder.stop] (the same, by its name).

        Warns with a ``DeprecationWarning``.
        """
        warnings.warn(
            "Recorder.fail(reason) is deprecated; use Recorder.stop(reason)",
            DeprecationWarning,
            stacklevel=2,
        )
        self.stop(reason)

    def trajectory(self) -> Trajectory:
        """The records as a [`Trajectory`][] (``duration``: the last time recorded)."""
        if not self._rows:
            raise ShapeError("nothing recorded yet")
        arrays = {k: np.array(v) for k, v in self._rows.items()}
        diag = {k: np.array(v) for k, v in self._diagnostics.items()}
        if not np.isfinite(diag["step_time_us"]).any():  # the loop timed nothing
            del diag["step_time_us"]
        t = arrays["t"]
        meta = dict(self.meta, duration=float(t[-1]))
        if self.controller is not None:  # the weights as they are now, for a warm start
            meta["learned"] = self.controller.learned()
        if len(t) > 1:
            meta.setdefault("control_period", float(np.median(np.diff(t))))
        return Trajectory(**arrays, diagnostics=diag, meta=meta)

    def write(self, out: str | os.PathLike[str], *, figures: bool = True) -> dict[str, Any]:
        """Write ``metrics.json``, ``trajectory.npz`` and the run's figures; return the metrics."""
        folder = output_dir(Path(out), "out")
        traj = self.trajectory()
        metrics = write_run(traj, folder)
        if figures:  # matplotlib only when figures are asked for, not at `import hybridnn`
            from hybridnn.reports.plots import standard_figures

            robot = self.controller.robot if isinstance(self.controller, HybridController) else None
            standard_figures(traj, folder, str(self.meta.get("case", "")), robot)
        return metrics
