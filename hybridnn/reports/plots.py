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
from hybridnn.model.joints import Joint, JointTable  # noqa: E402
from hybridnn.model.robot import RobotModel  # noqa: E402
from hybridnn.simulation.limits import run_joints  # noqa: E402
from hybridnn.simulation.metrics import (  # noqa: E402
    force_error,
    limit_breach,
    position_error,
    rms_window_start,
)
from hybridnn.simulation.path_errors import SurfaceView, path_errors, surface_view  # noqa: E402
from hybridnn.simulation.trajectory import Trajectory  # noqa: E402

#: Statuses of runs that stayed within their limits.
BOUNDED = ("ok", "off-target")
_FLOOR = 1e-14  # errors below this are drawn at this level on log axes


def failures(runs: Mapping[str, Trajectory]) -> str:
    """``"FAILED: name: reason; ..."`` for the runs that failed, else empty.

    A run fails if it stopped, or if its record is beyond its limits (effort, joint range,
    force bound: [`limit_breach`][hybridnn.simulation.metrics.limit_breach]), as its
    metrics say.
    """
    bad = []
    for name, traj in runs.items():
        failed = traj.meta.get("status") == "failed"
        reason = str(traj.meta.get("reason", "")) if failed else limit_breach(traj)
        if failed or reason:
            bad.append(f"{name}: {reason}" if name else reason)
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
        head = fig.get_suptitle()
        banner = textwrap.shorten(banner, 110)
        fig.suptitle(f"{head}\n{banner}" if head else banner, color="C3", fontsize=10)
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
        3, 1, figsize=(8.5, 8), sharex=True, gridspec_kw={"height_ratios": [3, 2, 2]}
    )
    p = traj.force.shape[1]
    sensed = _sensor_differs(traj)
    for ax in (a, d):
        for i in range(p):  # the true, the measured and the desired force per direction
            _force_curves(ax, traj, i, p, sensed)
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
    _legend_beside(a)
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
    b.set_ylabel("$|F - F_d|$, true force [N]")
    b.set_xlabel("time [s]")
    a.set_title(f"Force tracking, {title}" if title else "Force tracking")
    return save_figure(fig, path, {"": traj})


def _sensor_differs(traj: Trajectory) -> bool:
    """Whether the controller's measured force is not the plant's true one (a sensor model)."""
    measured = traj.force_measured
    if measured.shape != traj.force.shape:
        return True
    scale = max(float(np.abs(traj.force).max()) if traj.force.size else 0.0, 1e-9)
    return not np.allclose(measured, traj.force, rtol=0.0, atol=1e-9 * scale)


def _force_curves(ax: plt.Axes, traj: Trajectory, i: int, p: int, sensed: bool) -> None:
    """Direction ``i``: the plant's contact force, the sensor's reading (if other), ``Fd``."""
    tag = f"$_{i + 1}$" if p > 1 else ""
    what = "true contact force (plant)" if sensed else "contact force (plant = sensor)"
    ax.plot(traj.t, traj.force[:, i], label=f"F{tag}: {what}", lw=1.6, color=f"C{3 * i}")
    if sensed and traj.force_measured.shape[1] > i:
        ax.plot(
            traj.t,
            traj.force_measured[:, i],
            "-.",
            lw=1.3,
            color=f"C{3 * i + 2}",
            zorder=3,  # over the desired force it is regulated to
            label=f"F{tag}: measured (sensor, as the controller got it)",
        )
    ax.plot(
        traj.t,
        traj.force_desired[:, i],
        "--",
        label=f"$F_d${tag}: desired",
        lw=1.4,
        color=f"C{3 * i + 1}",
    )


def _legend_beside(ax: plt.Axes, **kw: Any) -> None:
    """The legend to the right of the axes, never over a curve."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False, **kw)


def position_figure(
    traj: Trajectory, title: str = "", robot: RobotModel | None = None
) -> plt.Figure:
    """The path on the surface over the desired one, and the error split as a user reads it.

    Left: the tool's path (solid) over the desired one (dashed) in the surface's own
    coordinates ([`surface_view`][hybridnn.simulation.path_errors.surface_view]: a table
    from above, a cylinder or a sphere unrolled), from the desired start. Right, on log
    scales: the error along the desired path, across it and along the normal
    ([`path_errors`][hybridnn.simulation.path_errors.path_errors]), and the tool axis' angle
    to the normal where the run's arm is known (``robot``, else rebuilt from the run's
    record). The figure of [`plot_position`][].
    """
    view, err = surface_view(traj), path_errors(traj, robot=robot)
    fig = plt.figure(figsize=(11, 6.2))
    grid = fig.add_gridspec(2 if err.orientation is not None else 1, 2, width_ratios=[1.0, 1.25])
    m = fig.add_subplot(grid[:, 0])
    _surface_map(m, view)
    a = fig.add_subplot(grid[0, 1])
    names = ("along the path", "across the path") if err.moving else view.names
    curves = [(names[0], err.along, "C0"), (names[1], err.across, "C2")][: err.free]
    label = "along the normal" if err.depth is not None else "along the normals"
    label += ", beyond the depth $F_d/k$" + ("" if err.free else " (no direction free of force)")
    curves.append((label, err.normal, "C3"))
    for name, e, color in curves:
        _log_error(a, traj.t, np.abs(e), name, color=color, lw=1.3)
    a.set_ylabel("|tool - desired| [m]")
    _log_bottom(a)
    _window(a, traj)
    a.legend(loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=2, fontsize=7.5, frameon=False)
    if err.orientation is not None:
        b = fig.add_subplot(grid[1, 1], sharex=a)
        _log_error(b, traj.t, np.degrees(err.orientation), "", color="C4", lw=1.3)
        b.set_ylabel("tool axis to the normal [deg]")
        _log_bottom(b)
        _window(b, traj)
        b.set_xlabel("time [s]")
    else:
        a.set_xlabel("time [s]")
    head = f"End-effector path, {title}" if title else "End-effector path"
    fig.suptitle(head, fontsize=11)
    return fig


def _log_bottom(ax: plt.Axes) -> None:
    """A log axis' bottom at its curves' small values, not at a sample that is exactly zero."""
    values = np.concatenate([np.asarray(line.get_ydata(), dtype=float) for line in ax.lines])
    shown = values[values > 2.0 * _FLOOR]
    if shown.size:
        ax.set_ylim(bottom=0.3 * float(np.percentile(shown, 1)))


def _window(ax: plt.Axes, traj: Trajectory) -> None:
    """Shade the time before the RMS window (the settling the metrics leave out)."""
    if len(traj):
        label = "before the RMS window"
        ax.axvspan(float(traj.t[0]), rms_window_start(traj), color="0.92", zorder=0, label=label)


def _surface_map(ax: plt.Axes, view: SurfaceView) -> None:
    """The desired path (dashed, wide) with the tool's over it, in millimetres."""
    d, x = 1e3 * view.desired, 1e3 * view.actual
    ax.plot(d[:, 0], d[:, 1], "--", color="C1", lw=2.6, label="desired")
    ax.plot(x[:, 0], x[:, 1], color="C0", lw=1.2, label="tool")
    if len(x):
        ax.plot(*d[0], "o", color="k", ms=5, label="start")
        ax.plot(*x[-1], "x", color="C0", ms=7, mew=1.8, label="tool at the end")
    ax.set_aspect("equal", adjustable="datalim")
    span = np.ptp(np.r_[d, x], axis=0) if len(x) else np.zeros(2)
    if float(span.max()) < 1.0:  # a hold: a millimetre around the point
        c = d[0] if len(d) else np.zeros(2)
        ax.set_xlim(c[0] - 1.0, c[0] + 1.0)
        ax.set_ylim(c[1] - 1.0, c[1] + 1.0)
    ax.set_xlabel(f"{view.names[0]} [mm]")
    ax.set_ylabel(f"{view.names[1]} [mm]")
    ax.grid(True, alpha=0.4)
    ax.set_title(f"on the {_VIEW_TITLES.get(view.kind, view.kind)}", fontsize=9)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=8, frameon=False)


#: What the path map is drawn on, by the view's kind.
_VIEW_TITLES = {
    "table": "table, from above",
    "plane": "plane, seen from the free side",
    "line": "arm's plane",
    "sphere": "sphere, unrolled about the path",
    "cylinder": "cylinder, unrolled",
    "heightmap": "height map, from above",
}


def plot_position(
    traj: Trajectory, path: str | Path, title: str = "", robot: RobotModel | None = None
) -> Path:
    """The path on the surface and its errors ([`position_figure`][])."""
    return save_figure(position_figure(traj, title, robot), path, {"": traj})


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


#: A joint's limit closer to its curve than this share of the panel's span, or than
#: ``_NEAR`` [rad or m], is drawn in the panel (a farther one is written in its title).
_LIMIT_VIEW, _NEAR = 1.0, 0.3


def _view(values: np.ndarray, lower: float, upper: float) -> tuple[float, float, list[float]]:
    """A panel's y range around ``values`` and the limits it shows (NaN: none)."""
    lo, hi = (float(values.min()), float(values.max())) if values.size else (0.0, 1.0)
    reach = max(_LIMIT_VIEW * (hi - lo), _NEAR)
    shown = [b for b in (lower, upper) if np.isfinite(b) and lo - reach <= b <= hi + reach]
    lo, hi = min([lo, *shown]), max([hi, *shown])
    pad = max(0.08 * (hi - lo), 1e-3)
    return lo - pad, hi + pad, shown


def _range_text(joint: Joint, values: np.ndarray) -> str:
    """A panel's title after the name: its range and how close the run came to an end."""
    if joint.kind == "continuous":
        return "continuous, unwrapped"
    if joint.lower is None and joint.upper is None:
        return f"{joint.kind}, no range"
    kind = "prismatic " if joint.kind == "prismatic" else ""
    text = f"{kind}{_bound(joint.lower)} .. {_bound(joint.upper)} {joint.unit}"
    lo = -np.inf if joint.lower is None else joint.lower
    hi = np.inf if joint.upper is None else joint.upper
    if not values.size:
        return text
    margin = float(min(values.min() - lo, hi - values.max()))
    return f"{text}, {abs(margin):.2g} {'beyond' if margin < 0.0 else 'to spare'}"


def _bound(value: float | None) -> str:
    return "-" if value is None else f"{value:.3g}"


def _joint_panel(ax: plt.Axes, t: np.ndarray, values: np.ndarray, joint: Joint) -> None:
    """One joint: its coordinate over time, its limits in view, any excursion beyond them."""
    ax.plot(t, values, lw=1.4, color="C0", label=joint.name)
    lower = np.nan if joint.lower is None else joint.lower
    upper = np.nan if joint.upper is None else joint.upper
    lo, hi, shown = _view(values, lower, upper)
    for b in shown:
        ax.axhline(b, color="C3", ls="--", lw=1.1, label="_limit")
    if np.isfinite(lower) and lo < lower:
        ax.axhspan(lo, lower, color="C3", alpha=0.12, lw=0)  # beyond the range
    if np.isfinite(upper) and hi > upper:
        ax.axhspan(upper, hi, color="C3", alpha=0.12, lw=0)
    ax.set_ylim(lo, hi)
    ax.set_title(f"{joint.name}: {_range_text(joint, values)}", fontsize=8.5, loc="left")
    ax.set_ylabel(f"[{joint.unit}]", fontsize=8)
    ax.tick_params(labelsize=8)
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.grid(True, alpha=0.4)


def _run_table(traj: Trajectory) -> JointTable:
    """The run's joints (those it stored; else one per entry of ``q``, named as recorded)."""
    table = run_joints(traj.meta, traj.q.shape[1])
    if table is not None:
        return table
    n = traj.q.shape[1]
    return JointTable.from_ranges(joint_labels(traj, n), [None] * n, [None] * n)


def joints_figure(traj: Trajectory, title: str = "") -> plt.Figure:
    """One panel per joint: its own coordinate over time, its name, kind and range.

    A continuous joint's angle (from its cosine and sine in ``q``) is unwrapped; a limit
    near the curve is drawn (dashed red, the region beyond it shaded), a far one written in
    the panel's title. The figure of [`plot_joints`][].
    """
    table = _run_table(traj)
    positions = table.unwrapped(traj.q)
    n = len(table)
    cols = 1 if n <= 3 else 2
    rows = -(-n // cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(10.5, 1.0 + 1.75 * rows), sharex=True, squeeze=False
    )
    for j, joint in enumerate(table):
        _joint_panel(axes.flat[j], traj.t, positions[:, j], joint)
    for ax in axes.flat[n:]:
        ax.remove()
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    if n % cols:
        axes[-2, -1].xaxis.set_tick_params(labelbottom=True)
        axes[-2, -1].set_xlabel("time [s]")
    head = f"Joint positions, {title}" if title else "Joint positions"
    fig.suptitle(head, fontsize=11)
    return fig


def plot_joints(traj: Trajectory, path: str | Path, title: str = "") -> Path:
    """Each joint's position in its own coordinate, with its limits ([`joints_figure`][])."""
    fig = joints_figure(traj, title)
    return save_figure(fig, path, {"": traj})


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


def standard_figures(
    traj: Trajectory, out_dir: str | Path, title: str = "", robot: RobotModel | None = None
) -> Sequence[Path]:
    """Force, the path on the surface, joints and torques of one run.

    ``robot``: the run's arm, for the tool's orientation (else rebuilt from the run's record).
    """
    out = Path(out_dir)
    return [
        plot_force(traj, out / "force.png", title),
        plot_position(traj, out / "position.png", title, robot),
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
