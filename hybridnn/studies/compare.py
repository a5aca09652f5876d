"""``hybridnn compare``: the paper's controller beside Raibert-Craig and impedance control.

Every controller runs on the same arm, surface, references and integrator: the
scenario's plant, sampled at the scenario's step (the baselines have internal state and
run sampled), RK4 for the plant. The paper's controller also runs in its continuous mode
(``hybridnn (continuous)``) as in the paper's own simulations. Baselines compensate
gravity with the same nominal model the scenario gives the paper's controller.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hybridnn.control.impedance import ImpedanceController
from hybridnn.control.raibert_craig import RaibertCraigController
from hybridnn.exceptions import ConfigurationError
from hybridnn.files import atomic_write_text, output_dir
from hybridnn.scenarios.build import (
    Scenario,
    build_scenario,
    check_duration,
    scenario_nominal,
    settle_window,
)
from hybridnn.simulation.loop import Mode, simulate
from hybridnn.simulation.metrics import compute_metrics, force_error, position_error
from hybridnn.simulation.trajectory import Trajectory

CONTROLLERS = ("hybridnn", "hybridnn-continuous", "raibert-craig", "impedance")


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
    sections = {k: dict(v) for k, v in scenario.sections.items()}
    sections["simulation"].update(mode=mode, control_period=None)
    return dataclasses.replace(scenario, sections=sections)


def run_controller(scenario: Scenario, name: str, duration: float | None = None) -> Trajectory:
    """Run one controller on the scenario (for ``duration`` seconds if given).

    Raises:
        ConfigurationError: for an unknown controller name.
        ScenarioError: for a bad scenario or duration.
    """
    if name not in CONTROLLERS:
        raise ConfigurationError(f"unknown controller {name!r}; valid: {', '.join(CONTROLLERS)}")
    run = check_duration(scenario, duration, "--duration")
    mode: Mode = "continuous" if name == "hybridnn-continuous" else "sampled"
    built = build_scenario(_every_step(scenario, mode))
    sim = scenario["simulation"]
    dt = sim["dt"]
    c = scenario["controller"]
    plant, hyb, q0 = built.plant, built.controller, built.q0
    limits = built.limits
    ran = dict(scenario.to_dict(), duration=run)
    meta = {"case": name, "scenario": ran, "window_start": settle_window(scenario, run)}
    if name.startswith("hybridnn"):
        return simulate(plant, hyb, run, q0, dt=dt, mode=mode, limits=limits, meta=meta)
    robot = hyb.robot  # the true kinematics (and dynamics, for the known model)
    known = c["compensator"] == "known"
    nominal = robot if known else scenario_nominal(scenario, robot)
    cls = RaibertCraigController if name == "raibert-craig" else ImpedanceController
    ctrl = cls(
        robot.copy(),
        hyb.surface,
        hyb.force_ref,
        hyb.motion_ref,
        nominal,
        q0,
        period=dt,
        orientation=hyb.orientation,
    )
    return simulate(
        plant,
        ctrl,
        run,
        q0,
        dt=dt,
        mode="sampled",
        limits=limits,
        meta=meta,  # type: ignore[arg-type]
    )


def compare(
    scenario: Scenario,
    controllers: Sequence[str] = CONTROLLERS,
    out: str | Path = "out/compare",
    *,
    duration: float | None = None,
) -> list[dict[str, Any]]:
    """Run each controller; write ``compare.md``, ``compare.json`` and ``compare.png``.

    Raises:
        ConfigurationError: for an unknown controller name (before anything runs).
    """
    for name in controllers:
        if name not in CONTROLLERS:
            raise ConfigurationError(
                f"unknown controller {name!r}; valid: {', '.join(CONTROLLERS)}"
            )
    out = output_dir(out)
    check_duration(scenario, duration, "--duration")
    rows, runs = [], {}
    for name in controllers:
        t0 = time.perf_counter()
        traj = run_controller(scenario, name, duration)
        wall = time.perf_counter() - t0
        m = compute_metrics(traj)
        rows.append(
            {
                "controller": name,
                "status": m["status"],
                "reason": m["reason"],
                "force_error_rms": m["force_error_rms"],
                "position_error_rms": m["position_error_rms"],
                "torque_peak": m["torque_peak"],
                "force_peak": m["force_peak"],
                "settling_time": settling_time(traj),
                "wall_time": wall,
            }
        )
        runs[name] = traj
    atomic_write_text(out / "compare.json", json.dumps(rows, indent=2) + "\n")
    atomic_write_text(out / "compare.md", compare_table(rows))
    plot_compare(runs, out / "compare.png", scenario[""]["name"] or "scenario")
    return rows


def compare_table(rows: Sequence[dict[str, Any]]) -> str:
    """The comparison as a Markdown table."""
    lines = [
        "| controller | status | force err RMS [N] | pos err RMS [mm] | torque peak [N m] | "
        "peak force [N] | settling (5 %) [s] | run time [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        st = "never" if r["settling_time"] is None else f"{r['settling_time']:.2f}"
        lines.append(
            f"| {r['controller']} | {r['status']} | {r['force_error_rms']:.3g} | "
            f"{1e3 * r['position_error_rms']:.3g} | {r['torque_peak']:.1f} | "
            f"{r['force_peak']:.3g} | {st} | {r['wall_time']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def plot_compare(runs: dict[str, Trajectory], path: Path, title: str) -> Path:
    """Force and position errors of all controllers overlaid (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, (name, traj) in enumerate(runs.items()):
        label = name
        if traj.meta.get("status") != "ok":
            label = f"{name} (failed at t = {traj.t[-1]:.2f} s)"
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
