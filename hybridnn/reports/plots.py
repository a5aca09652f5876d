"""Figures of a run: force tracking, task-space tracking, joints, torques, weights.

Every function writes one PNG and returns its path. Error panels use a log scale so
that both a 10 N transient and a 1e-9 N steady state can be read.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hybridnn.files import atomic_open  # noqa: E402
from hybridnn.simulation.metrics import (  # noqa: E402
    force_error,
    position_error,
    rms_window_start,
)
from hybridnn.simulation.trajectory import Trajectory  # noqa: E402

#: Statuses of runs that stayed within their limits.
BOUNDED = ("ok", "off-target")
_FLOOR = 1e-14  # errors below this are drawn at this level on log axes


def failures(runs: Mapping[str, Trajectory]) -> str:
    """``"FAILED: name: reason; ..."`` for the runs that failed, else empty."""
    bad = [
        f"{name}: {traj.meta.get('reason', '')}" if name else str(traj.meta.get("reason", ""))
        for name, traj in runs.items()
        if traj.meta.get("status") == "failed"
    ]
    return "FAILED: " + "; ".join(bad) if bad else ""


def save_figure(
    fig: plt.Figure, path: str | Path, runs: Mapping[str, Trajectory] | None = None
) -> Path:
    """Lay out, write (110 dpi, atomically) and close a figure; return its path.

    A figure of a failed run says so, with the reason, in red above its panels.
    """
    path = Path(path)
    banner = failures(runs or {})
    if banner:
        fig.suptitle(textwrap.shorten(banner, 110), color="C3", fontsize=10)
    fig.tight_layout()
    with atomic_open(path) as fh:
        fig.savefig(fh, dpi=110, format="png")
    plt.close(fig)
    return path


def _log_error(ax: plt.Axes, t: np.ndarray, err: np.ndarray, label: str, **kw: object) -> None:
    ax.semilogy(t, np.maximum(err, _FLOOR), label=label, **kw)
    ax.grid(True, which="major", alpha=0.4)


def plot_force(traj: Trajectory, path: str | Path, title: str = "") -> Path:
    """Force over the whole run (peak marked), its steady state in detail, the error.

    The top panel shows every sample (the first contact and the peak included, the force
    bound if the run has one); the middle one the window of the RMS errors; the bottom
    one ``|F - Fd|`` on a log scale.
    """
    fig, (a, d, b) = plt.subplots(
        3, 1, figsize=(7, 8), sharex=True, gridspec_kw={"height_ratios": [3, 2, 2]}
    )
    p = traj.force.shape[1]
    for ax in (a, d):
        for i in range(p):  # one pair of curves per force direction (plane)
            tag = f"$_{i + 1}$" if p > 1 else ""
            ax.plot(traj.t, traj.force[:, i], label=f"F{tag} (measured)", lw=1.6, color=f"C{2 * i}")
            ax.plot(
                traj.t,
                traj.force_desired[:, i],
                "--",
                label=f"$F_d${tag} (desired)",
                lw=1.4,
                color=f"C{2 * i + 1}",
            )
        ax.grid(True, alpha=0.4)
    a.set_ylabel("force [N]")
    bound = traj.meta.get("max_force")
    if bound is not None:
        for n, f in enumerate(np.atleast_1d(bound)):
            a.axhline(f, color="C3", ls=":", lw=1.2, label="force bound" if n == 0 else None)
    if len(traj):
        k, j = np.unravel_index(int(np.argmax(traj.force)), traj.force.shape)
        peak, when = float(traj.force[k, j]), float(traj.t[k])
        a.plot([when], [peak], "o", color="C3", ms=5)
        a.annotate(
            f"peak {peak:.3g} N at {when:.3g} s",
            (when, peak),
            xytext=(8, -4),
            textcoords="offset points",
            va="top",
            fontsize=9,
        )
        top = max(1.15 * peak, 1.05 * float(np.max(bound)) if bound is not None else 0.0)
        a.set_ylim(min(0.0, float(traj.force.min())) - 0.5, top + 0.5)  # the bound in view
    a.legend(loc="lower right", fontsize=8)
    start = rms_window_start(traj)
    late = traj.t >= start
    values = np.r_[traj.force[late].ravel(), traj.force_desired[late].ravel()]
    lo, hi = (float(values.min()), float(values.max())) if values.size else (0.0, 1.0)
    pad = max(1e-6, 0.1 * (hi - lo), 1e-4 * abs(hi))
    d.set_ylim(lo - pad, hi + pad)
    d.set_ylabel(f"from t = {start:g} s [N]")
    d.ticklabel_format(axis="y", useOffset=False)
    d.axvspan(float(traj.t[0]) if len(traj) else 0.0, start, color="0.9", zorder=0)
    _log_error(b, traj.t, force_error(traj), "$|F - F_d|$", color="C3")
    b.set_ylabel("force error [N]")
    b.set_xlabel("time [s]")
    b.legend(loc="upper right", fontsize=8)
    a.set_title(f"Force tracking, {title}" if title else "Force tracking")
    return save_figure(fig, path, {"": traj})


def plot_position(traj: Trajectory, path: str | Path, title: str = "") -> Path:
    """Task coordinates against their desired values, and the error along the surface."""
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    names = ["$x_1$", "$x_2$", "$x_3$"]
    for i in range(traj.x.shape[1]):
        a.plot(traj.t, traj.x[:, i], color=f"C{i}", lw=1.6, label=f"{names[i]}")
        a.plot(traj.t, traj.x_desired[:, i], "--", color=f"C{i}", lw=1.2, label=f"{names[i]}d")
    a.set_ylabel("tool position [m]")
    a.legend(loc="best", ncol=2)
    a.grid(True, alpha=0.4)
    _log_error(b, traj.t, position_error(traj), "$|K^-(x - x_d)|$", color="C3")
    b.set_ylabel("error along surface [m]")
    b.set_xlabel("time [s]")
    b.legend(loc="best")
    a.set_title(f"End-effector trajectory, {title}" if title else "End-effector trajectory")
    return save_figure(fig, path, {"": traj})


def joint_labels(traj: Trajectory, n: int) -> list[str]:
    """The URDF's joint names a run recorded (``joint 1..n`` for a run without them)."""
    names = traj.meta.get("joint_names") or []
    return list(names) if len(names) == n else [f"joint {i + 1}" for i in range(n)]


def _joint_lines(ax: plt.Axes, traj: Trajectory, data: np.ndarray, **kw: Any) -> None:
    """One curve per joint, named, the legend beside the axes (never on the curves)."""
    for i, name in enumerate(joint_labels(traj, data.shape[1])):
        ax.plot(traj.t, data[:, i], lw=1.4, color=f"C{i % 10}", label=name, **kw)
    ax.grid(True, alpha=0.4)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)


def _per_joint(
    traj: Trajectory, data: np.ndarray, ylabel: str, head: str, path: str | Path
) -> Path:
    fig, ax = plt.subplots(figsize=(8.5, 4))
    _joint_lines(ax, traj, data)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(head)
    return save_figure(fig, path, {"": traj})


def plot_joints(traj: Trajectory, path: str | Path, title: str = "") -> Path:
    """Joint trajectories."""
    head = f"Joint trajectories, {title}" if title else "Joint trajectories"
    return _per_joint(traj, traj.q, "joint position [rad]", head, path)


def plot_joint_velocities(traj: Trajectory, path: str | Path, title: str = "") -> Path:
    """Joint velocities."""
    head = f"Joint velocities, {title}" if title else "Joint velocities"
    return _per_joint(traj, traj.v, "joint velocity [rad/s]", head, path)


def plot_torques(traj: Trajectory, path: str | Path, title: str = "") -> Path:
    """Commanded joint torques and, where the URDF has efforts, each as a share of its limit.

    The lower panel's line at 1 is every joint's effort limit: a curve above it is a
    joint commanded beyond what its motor gives.
    """
    head = f"Joint torques, {title}" if title else "Joint torques"
    effort: list[float | None] = traj.meta.get("effort_limits") or []
    if not any(effort) or len(effort) != traj.tau.shape[1]:
        return _per_joint(traj, traj.tau, "torque [N m]", head, path)
    fig, (a, b) = plt.subplots(2, 1, figsize=(8.5, 6), sharex=True)
    _joint_lines(a, traj, traj.tau)
    a.set_ylabel("torque [N m]")
    a.set_title(head)
    bound = np.array([e or np.inf for e in effort])
    _joint_lines(b, traj, np.abs(traj.tau) / bound)
    b.axhline(1.0, color="k", lw=1.2, ls="--")
    b.text(traj.t[0], 1.0, " URDF effort limit", va="bottom", fontsize=8)
    b.set_ylim(0.0, max(1.15, 1.05 * float(np.nanmax(np.abs(traj.tau) / bound))))
    b.set_ylabel("|torque| / effort limit")
    b.set_xlabel("time [s]")
    b.get_legend().remove()  # the upper panel's names the same colours
    return save_figure(fig, path, {"": traj})


def plot_error_overlay(
    runs: Mapping[str, Trajectory], path: str | Path, title: str = "Force error, all cases"
) -> Path:
    """Force and position errors of several runs on shared log axes."""
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, (name, traj) in enumerate(runs.items()):
        _log_error(a, traj.t, force_error(traj), name, color=f"C{i}", lw=1.2)
        _log_error(b, traj.t, position_error(traj), name, color=f"C{i}", lw=1.2)
    a.set_ylabel("$|F - F_d|$ [N]")
    b.set_ylabel("$|K^-(x - x_d)|$ [m]")
    b.set_xlabel("time [s]")
    a.legend(loc="upper right", ncol=3, fontsize=8)
    a.set_title(title)
    return save_figure(fig, path, runs)


def plot_weights(runs: Mapping[str, Trajectory], path: str | Path) -> Path:
    """Frobenius norms of the network weights over time."""
    fig, ax = plt.subplots(figsize=(8.5, 4))
    for i, (name, traj) in enumerate(runs.items()):
        d = traj.diagnostics
        if "weight_norm_W" not in d or np.all(np.isnan(d["weight_norm_W"])):
            continue
        # runs whose weights coincide stay visible: later ones thinner, on top
        width = 2.8 - 0.5 * min(i, 4)
        ax.plot(traj.t, d["weight_norm_W"], color=f"C{i}", lw=width, label=f"|W| {name}")
        ax.plot(traj.t, d["weight_norm_V"], ":", color=f"C{i}", lw=width, label=f"|V| {name}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("Frobenius norm")
    ax.set_yscale("symlog", linthresh=0.1)  # |V| (about 1) and |W| (up to 100) both readable
    ax.grid(True, alpha=0.4)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.set_title("Network weights")
    return save_figure(fig, path, runs)


def standard_figures(traj: Trajectory, out_dir: str | Path, title: str = "") -> Sequence[Path]:
    """Force, position along the surface, joints and torques of one run."""
    out = Path(out_dir)
    return [
        plot_force(traj, out / "force.png", title),
        plot_position(traj, out / "position.png", title),
        plot_joints(traj, out / "joints.png", title),
        plot_torques(traj, out / "torques.png", title),
    ]


def plot_sweep(rows: list[dict[str, Any]], path: str | Path, tolerance: float) -> Path:
    """Distributions of the force and position errors of a sweep's bounded runs."""
    ok = [r for r in rows if r.get("status") in BOUNDED]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    fe = np.array([r["force_error_rms"] for r in ok])
    pe = 1e3 * np.array([r["position_error_rms"] for r in ok])
    if fe.size:
        lo = max(fe.min(), 1e-12)
        hi = max(fe.max(), 1.01 * lo)  # one run, or all alike: still a non-empty range
        bins = np.logspace(np.log10(lo), np.log10(hi), 30)
        a.hist(fe, bins=bins, color="C0")
        a.set_xscale("log")
        fd = np.mean([r.get("force_desired_mean", 0) for r in ok])
        a.axvline(tolerance * fd, color="C3", ls="--", label=f"{100 * tolerance:g} % of Fd")
        a.legend()
    a.set_xlabel("force error RMS [N]")
    a.set_ylabel("runs")
    if pe.size:
        lo, hi = float(pe.min()), float(pe.max())
        if hi <= lo:  # all runs alike: a small range around the value
            lo, hi = lo - 1e-6 * max(abs(lo), 1e-9), hi + 1e-6 * max(abs(hi), 1e-9)
        b.hist(pe, bins=np.linspace(lo, hi, 31), color="C2")
    b.set_xlabel("position error RMS [mm]")
    b.set_ylabel("runs")
    fig.suptitle(f"{len(ok)} of {len(rows)} runs bounded")
    return save_figure(fig, path)
