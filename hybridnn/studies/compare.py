"""``hybridnn compare``: the paper's controller beside Raibert-Craig and impedance control.

Every controller runs on the same arm, surface, references and integrator: the
scenario's plant, sampled at the scenario's step (the baselines have internal state and
run sampled), RK4 for the plant, under the same run limits (the force bound, the efforts,
the joint ranges). The paper's controller also runs in its continuous mode
(``hybridnn-continuous``) as in the paper's own simulations. The baselines compensate
gravity with the same nominal model the scenario gives the paper's controller and start
and are bounded as it is: its soft start, touch cap, torque and torque-rate limits
([`Envelope.of`][hybridnn.control.envelope.Envelope.of]), so a row compares laws, not
starts.

A run that stopped (it left its limits) has a row that says when and why, and no RMS: its
window was never run through. The first controller named is the one under test (``hybridnn``
by default): ``hybridnn compare`` exits with its status; a baseline that fails is a result.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hybridnn.control.cartesian import CartesianBase
from hybridnn.control.envelope import Envelope
from hybridnn.exceptions import ConfigurationError
from hybridnn.files import atomic_write_text, check_output_dir, output_dir
from hybridnn.scenarios.build import (
    Scenario,
    build_scenario,
    check_duration,
    settle_window,
)
from hybridnn.scenarios.registry import CONTINUOUS, CONTROLLERS, DEFAULT_CONTROLLERS
from hybridnn.simulation.loop import Mode, simulate
from hybridnn.simulation.metrics import compute_metrics, force_error, position_error
from hybridnn.simulation.trajectory import Trajectory


def controller_names() -> tuple[str, ...]:
    """Every name ``compare`` takes: the registered controllers and the continuous run."""
    names = list(CONTROLLERS)
    return (*names[:1], CONTINUOUS, *names[1:])


def check_names(names: Sequence[str]) -> None:
    """Refuse a controller name that is not registered (before anything runs).

    Raises:
        ConfigurationError: naming the valid ones.
    """
    valid = controller_names()
    for name in names:
        if name not in valid:
            raise ConfigurationError(f"unknown controller {name!r}; valid: {', '.join(valid)}")


def settling_time(traj: Trajectory, fraction: float = 0.05) -> float | None:
    """Last time the force error exceeds ``fraction`` of the mean desired force [s]."""
    err = force_error(traj)
    bound = fraction * max(float(np.mean(np.abs(traj.force_desired))), 1e-9)
    above = np.nonzero(err > bound)[0]
    if not len(above):
        return 0.0
    if above[-1] == len(err) - 1:
        return None  # never settled
    return float(traj.t[above[-1] + 1])


def _every_step(scenario: Scenario, mode: Mode) -> Scenario:
    """The scenario in ``mode`` with its controller stepped every ``dt`` (one period for all)."""
    return scenario.replace("simulation", mode=mode, control_period=None)


def run_controller(scenario: Scenario, name: str, duration: float | None = None) -> Trajectory:
    """Run one controller on the scenario (for ``duration`` seconds if given).

    Raises:
        ConfigurationError: for an unknown controller name.
        ScenarioError: for a bad scenario or duration.
    """
    check_names([name])
    run = check_duration(scenario, duration, "--duration")
    mode: Mode = "continuous" if name == CONTINUOUS else "sampled"
    kind = "hybridnn" if name == CONTINUOUS else name
    one = _every_step(scenario, mode).replace("controller", type=kind)
    built = build_scenario(one, run)
    if isinstance(built.controller, CartesianBase):  # the paper's controller's start and bounds
        built.controller.use_envelope(Envelope.of(built.hybrid))
    ran = dict(one.to_dict(), duration=run)
    meta = {"case": name, "scenario": ran, "window_start": settle_window(scenario, run)}
    return simulate(
        built.plant,
        built.controller,
        run,
        built.q0,
        dt=scenario.simulation.dt,
        mode=mode,
        limits=built.limits,
        meta=meta,
    )


def compare(
    scenario: Scenario,
    controllers: Sequence[str] = DEFAULT_CONTROLLERS,
    out: str | Path = "out/compare",
    *,
    duration: float | None = None,
) -> list[dict[str, Any]]:
    """Run each controller; write ``compare.md``, ``compare.json`` and ``compare.png``.

    Returns:
        One row per controller ([`compare_row`][]), the first marked ``under_test``.

    Raises:
        ConfigurationError: for no controller, or an unknown name (before anything runs).
    """
    if not controllers:
        raise ConfigurationError("no controller to compare", param="controllers")
    check_names(controllers)
    if CONTINUOUS in controllers and scenario.faults.link().active:
        raise ConfigurationError(
            f"{CONTINUOUS}: the scenario's missed and late control cycles ([faults]) need "
            "sampled mode; leave it out of --controllers"
        )
    check_duration(scenario, duration, "--duration")
    check_output_dir(out)
    rows, runs = [], {}
    for name in controllers:
        t0 = time.perf_counter()
        traj = run_controller(scenario, name, duration)
        rows.append(compare_row(name, traj, time.perf_counter() - t0))
        runs[name] = traj
    rows[0]["under_test"] = True
    out = output_dir(out)  # made once every controller has run
    atomic_write_text(out / "compare.json", json.dumps(rows, indent=2) + "\n")
    atomic_write_text(out / "compare.md", compare_table(rows))
    plot_compare(runs, out / "compare.png", scenario.top.name or "scenario")
    return rows


def stopped_at(traj: Trajectory) -> float | None:
    """When a run stopped, having left its limits [s]; None if it ran to its end."""
    if traj.meta.get("status") != "failed" or not len(traj):
        return None
    return float(traj.t[-1])


def compare_row(name: str, traj: Trajectory, wall: float) -> dict[str, Any]:
    """One controller's row: its status and reason, errors, peaks and times.

    A stopped run's row has ``stopped_at`` [s] and the reason (what it left, when), and
    no RMS or settling time (None): its window was not run through.
    """
    m = compute_metrics(traj)
    stop = stopped_at(traj)
    ran = stop is None
    return {
        "controller": name,
        "status": m["status"],
        "reason": m["reason"],
        "stopped_at": stop,
        "under_test": False,
        "force_error_rms": m["force_error_rms"] if ran else None,
        "position_error_rms": m["position_error_rms"] if ran else None,
        "torque_peak": m["torque_peak"],
        "force_peak": m["force_peak"],
        "settling_time": settling_time(traj) if ran else None,
        "wall_time": wall,
    }


def exit_status(rows: Sequence[dict[str, Any]]) -> str:
    """The status of the controller under test (the first row): what ``compare`` exits with."""
    under = [r for r in rows if r.get("under_test")] or list(rows[:1])
    return str(under[0]["status"]) if under else "ok"


def _number(value: float | None, fmt: str, scale: float = 1.0) -> str:
    return "-" if value is None else format(scale * value, fmt)


def _note(r: dict[str, Any]) -> str:
    """The last column: where and why a run stopped, or why it is not ok."""
    reason = str(r["reason"])
    if r.get("stopped_at") is not None:
        why = re.sub(r"^t = [-+.0-9e]+ s: ", "", reason)  # the loop's reason starts with its time
        return f"stopped at t = {r['stopped_at']:.4f} s: {why}"
    return reason if r["status"] != "ok" else ""


def compare_table(rows: Sequence[dict[str, Any]]) -> str:
    """The comparison as a Markdown table.

    A stopped run shows ``-`` for the RMS and settling columns and, last, where and why
    it stopped.
    """
    lines = [
        "| controller | status | force err RMS [N] | pos err RMS [mm] | torque peak [N m] | "
        "peak force [N] | settling (5 %) [s] | run time [s] | note |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        stopped = r.get("stopped_at") is not None
        st = "never" if r["settling_time"] is None and not stopped else None
        settle = st or _number(r["settling_time"], ".2f")
        lines.append(
            f"| {r['controller']} | {r['status']} | {_number(r['force_error_rms'], '.3g')} | "
            f"{_number(r['position_error_rms'], '.3g', 1e3)} | {r['torque_peak']:.1f} | "
            f"{r['force_peak']:.3g} | {settle} | {r['wall_time']:.1f} | {_note(r)} |"
        )
    return "\n".join(lines) + "\n"


def plot_compare(runs: dict[str, Trajectory], path: Path, title: str) -> Path:
    """Force and position errors of all controllers overlaid (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, (name, traj) in enumerate(runs.items()):
        stop = stopped_at(traj)
        label = name if stop is None else f"{name} (stopped at t = {stop:.3f} s)"
        a.semilogy(traj.t, np.maximum(force_error(traj), 1e-12), color=f"C{i}", lw=1.2, label=label)
        b.semilogy(traj.t, np.maximum(position_error(traj), 1e-12), color=f"C{i}", lw=1.2)
    a.set_ylabel("|F - Fd| [N]")
    b.set_ylabel("position error along surface [m]")
    b.set_xlabel("time [s]")
    for ax in (a, b):
        ax.grid(True, alpha=0.4)
    a.legend(fontsize=8, loc="upper right")
    a.set_title(f"Controllers compared: {title}")
    from hybridnn.reports.plots import save_figure

    return save_figure(fig, path)
