"""``hybridnn reproduce``: the paper's six cases, their metrics, figures and summary table."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, as_completed
from pathlib import Path
from typing import Any

from hybridnn.exceptions import ConfigurationError
from hybridnn.files import atomic_write_text, output_dir
from hybridnn.reports import plots
from hybridnn.scenarios.paper import CASES, FORCE, run_case
from hybridnn.simulation.run_folder import write_run
from hybridnn.simulation.trajectory import Trajectory
from hybridnn.studies.executors import local_pool

#: The paper's figures: file name, case, plot function (Figs. 3-14).
FIGURES: list[tuple[str, str, Callable[..., Path]]] = [
    ("fig03_force_known.png", "known", plots.plot_force),
    ("fig04_position_known.png", "known", plots.plot_position),
    ("fig05_joint_velocities_known.png", "known", plots.plot_joint_velocities),
    ("fig06_joints_known.png", "known", plots.plot_joints),
    ("fig07_force_incorrect.png", "incorrect", plots.plot_force),
    ("fig08_position_incorrect.png", "incorrect", plots.plot_position),
    ("fig09_force_nn.png", "nn", plots.plot_force),
    ("fig10_position_nn.png", "nn", plots.plot_position),
    ("fig11_joints_nn.png", "nn", plots.plot_joints),
    ("fig12_joint_velocities_nn.png", "nn", plots.plot_joint_velocities),
    ("fig13_varying_force_known.png", "varying-known", plots.plot_force),
    ("fig14_varying_force_nn.png", "varying-nn", plots.plot_force),
    ("extra_force_nominal-nn.png", "nominal-nn", plots.plot_force),
    ("extra_position_nominal-nn.png", "nominal-nn", plots.plot_position),
]

SUMMARY_COLUMNS = [
    ("case", "case", "{}"),
    ("status", "status", "{}"),
    ("window_start", "RMS from t [s]", "{:.3g}"),
    ("force_error_rms", "force err RMS [N]", "{:.3g}"),
    ("force_error_final", "force err final [N]", "{:.3g}"),
    ("force_error_max", "force err max after 1 s [N]", "{:.3g}"),
    ("force_peak", "peak force [N]", "{:.3g}"),
    ("force_peak_time", "peak at t [s]", "{:.3g}"),
    ("settle_time", "within 1 % from t [s]", "{:.3g}"),
    ("position_error_rms", "pos err RMS [m]", "{:.3g}"),
    ("torque_peak", "torque peak [N m]", "{:.1f}"),
    ("weight_norm_max", "max weight norm", "{:.3g}"),
    ("wall_time", "run time [s]", "{:.2f}"),
]


def _one_case(name: str, out: str, settings: dict[str, Any], viewer: Any = None) -> dict[str, Any]:
    if viewer is not None:
        from hybridnn.scenarios.paper import build_case
        from hybridnn.studies.viewing import scene_for

        plant, ctrl, _ = build_case(name, start_offset=settings.get("start_offset", 0.0))
        duration = settings.get("duration", 15.0)
        settings = dict(
            settings, callback=viewer.simulation_callback(scene_for(plant, ctrl, duration))
        )
    traj = run_case(name, **settings)
    metrics = write_run(traj, Path(out) / name)
    for fname, case, plot in FIGURES:
        if case == name:
            plot(traj, Path(out) / fname, CASES[name].title)
    return metrics


def summary_table(rows: Sequence[dict[str, Any]]) -> str:
    """A Markdown table of the metrics of several runs."""
    head = "| " + " | ".join(h for _, h, _ in SUMMARY_COLUMNS) + " |"
    sep = "|" + "|".join("---" for _ in SUMMARY_COLUMNS) + "|"
    lines = [head, sep]
    for row in rows:
        cells = []
        for key, _, fmt in SUMMARY_COLUMNS:
            value = row.get(key)
            cells.append("-" if value is None else fmt.format(value))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


#: A sampled force error above this share of the paper's desired force (and ten times the
#: continuous one) is bold in `modes_table`: the paper's settings lost in a 1 kHz loop.
LOST_IN_SAMPLING = 0.01


def modes_table(continuous: Sequence[dict[str, Any]], sampled: Sequence[dict[str, Any]]) -> str:
    """The README's table: each case's metrics in continuous time and sampled at 1 kHz.

    Args:
        continuous: The metrics of the cases run continuous (as in the paper).
        sampled: The same cases' metrics sampled.
    """

    def pair(c: float | None, s: float | None, fmt: str) -> str:
        if c is None:
            return "-"
        a, b = fmt.format(c), fmt.format(s)
        return a if a == b else f"{a} / {b}"

    lines = [
        "| case | force err RMS [N], continuous | sampled 1 kHz | pos err RMS [m], continuous "
        "| sampled 1 kHz | torque peak [N m] | max weight norm, continuous / sampled |",
        "|---|---|---|---|---|---|---|",
    ]
    for c, s in zip(continuous, sampled, strict=True):
        lost = s["force_error_rms"] > max(LOST_IN_SAMPLING * FORCE, 10 * c["force_error_rms"])
        sampled_force = f"{s['force_error_rms']:.3g}"
        lines.append(
            f"| {c['case']} | {c['force_error_rms']:.3g} "
            f"| {f'**{sampled_force}**' if lost else sampled_force} "
            f"| {c['position_error_rms']:.3g} | {s['position_error_rms']:.3g} "
            f"| {pair(c['torque_peak'], s['torque_peak'], '{:.1f}')} "
            f"| {pair(c['weight_norm_max'], s['weight_norm_max'], '{:.3g}')} |"
        )
    return "\n".join(lines) + "\n"


def _run_cases(
    names: list[str],
    out: str,
    settings: dict[str, Any],
    viewer: Any,
    executor: Executor | None,
    jobs: int,
    done: Callable[[], Any],
) -> dict[str, dict[str, Any]]:
    """Each case's metrics: here one after the other (a viewer, or one job), else on a pool."""
    results: dict[str, dict[str, Any]] = {}
    if viewer is not None or (executor is None and jobs == 1):
        for name in names:
            results[name] = _one_case(name, out, settings, viewer)
            done()
        return results
    with contextlib.ExitStack() as stack:
        pool = executor or stack.enter_context(local_pool(jobs))
        futures = {pool.submit(_one_case, n, out, settings): n for n in names}
        for fut in as_completed(futures):
            results[futures[fut]] = fut.result()
            done()
    return results


def reproduce(
    out: str | Path = "out",
    cases: Sequence[str] | None = None,
    *,
    jobs: int | None = None,
    executor: Executor | None = None,
    progress: bool = True,
    viewer: Any = None,
    **settings: Any,
) -> list[dict[str, Any]]:
    """Run the paper's cases, write their files and figures, return their metrics.

    Args:
        out: Output folder.
        cases: Case names (all of [`CASES`][] if omitted).
        jobs: Worker processes (default: the number of CPUs, at most the case count).
        executor: Any ``concurrent.futures.Executor`` to run the cases on instead.
        progress: Show a progress bar over the cases.
        viewer: A [`LiveViewer`][hybridnn.reports.live.LiveViewer] to show each case live (runs
            the cases one after the other in this process).
        **settings: Passed to [`run_case`][] (``duration``, ``dt``,
            ``mode``, ``start_offset``).
    """
    names = list(cases or CASES)
    for name in names:
        if name not in CASES:
            raise ConfigurationError(f"unknown case {name!r}; valid: {', '.join(CASES)}")
    out = output_dir(out)
    if jobs is not None and (int(jobs) != jobs or jobs < 1):
        raise ConfigurationError(f"jobs must be a whole number >= 1, got {jobs!r}", param="jobs")
    jobs = jobs or min(len(names), os.cpu_count() or 1)
    from tqdm import tqdm

    bar = tqdm(total=len(names), desc="paper cases", unit="case", disable=not progress)
    try:
        results = _run_cases(names, str(out), settings, viewer, executor, jobs, bar.update)
    finally:
        bar.close()
    rows = [results[n] for n in names]
    runs = {n: Trajectory.load(out / n / "trajectory.npz") for n in names}
    plots.plot_error_overlay(
        runs, out / "summary_errors.png", "Force and position errors, paper cases"
    )
    if any(r["weight_norm_max"] is not None for r in rows):
        plots.plot_weights(runs, out / "summary_weights.png")
    atomic_write_text(out / "summary.md", summary_table(rows))
    return rows
