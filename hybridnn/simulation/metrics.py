"""Numbers that summarise a run: force and position errors, torque peak, weight growth."""

from __future__ import annotations

from typing import Any

import numpy as np

from hybridnn.control.timing import step_summary
from hybridnn.model.surface_io import curved_from_dict
from hybridnn.simulation.limits import joint_label, joint_range_breach, run_joints
from hybridnn.simulation.trajectory import Trajectory

#: A run that stays within its limits but whose force error RMS is above this fraction of
#: the desired force, or whose position error RMS is above this distance [m], is reported
#: with status "off-target" (not "ok"), with the reason.
OFF_TARGET_FORCE = 0.1
OFF_TARGET_POSITION = 0.01
#: The force is settled once it stays within this fraction of the desired force.
SETTLE_BAND = 0.01


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def _max(x: np.ndarray | None) -> float | None:
    return float(x.max()) if x is not None and x.size else None


def _normals(surface: dict[str, Any], nx: int) -> np.ndarray:
    """The contact's normals ``(p, nx)`` from a run's surface description."""
    planes = surface["planes"] if surface.get("type") == "planes" else [surface]
    return np.array([np.asarray(pl["normal"], dtype=float)[:nx] for pl in planes])


def position_error(traj: Trajectory) -> np.ndarray:
    """``|K- (x - xd)|`` per sample [m]: the error in the directions free of force.

    On a curved surface ``K-`` is taken at each sample's tool point (an implicit surface's,
    whose function a run does not keep: at its anchor).
    """
    nx = traj.x.shape[1]
    e = traj.x - traj.x_desired
    curved = curved_from_dict(traj.meta["surface"])
    if curved is not None:
        out = np.empty(len(traj))
        for k, x in enumerate(traj.x):
            n = curved.normal_at(np.r_[x, 0.0] if nx == 2 else x)[:nx]
            out[k] = np.linalg.norm(e[k] - (e[k] @ n) / (n @ n) * n)
        return out
    N = _normals(traj.meta["surface"], nx)
    along = np.linalg.lstsq(N.T, e.T, rcond=None)[0].T @ N  # the part along the normals
    return np.linalg.norm(e - along, axis=1)


def force_error(traj: Trajectory) -> np.ndarray:
    """``|F - Fd|`` per sample [N]."""
    return np.linalg.norm(traj.force - traj.force_desired, axis=1)


def _torque_rate_peak(traj: Trajectory) -> float | None:
    if len(traj) < 2:
        return None
    period = float(traj.meta.get("control_period", traj.t[1] - traj.t[0]))
    return float(np.abs(np.diff(traj.tau, axis=0)).max() / period)


def _effort_limits(traj: Trajectory) -> np.ndarray | None:
    effort = traj.meta.get("effort_limits")
    if effort is None or not len(traj):
        return None
    return np.array([np.inf if e is None else e for e in effort], dtype=float)


def _effort_used(traj: Trajectory) -> float | None:
    limits = _effort_limits(traj)
    return None if limits is None else float((np.abs(traj.tau) / limits).max())


def force_peak(traj: Trajectory) -> dict[str, Any]:
    """The largest contact force of the whole run, first contact included.

    Returns:
        ``force_peak`` [N] (the largest ``F_i`` over every direction and sample),
        ``force_peak_time`` [s], ``force_peak_ratio`` (the largest ``max_t F_i / max_t Fd_i``
        over the directions), ``force_overshoot`` (``force_peak_ratio - 1``, at least 0)
        and ``settle_time`` [s] (from when ``|F - Fd|`` stays within ``SETTLE_BAND`` of the
        largest ``Fd``; None if it never does). None each for an empty run.
    """
    if not len(traj):
        keys = ("force_peak", "force_peak_time", "force_peak_ratio", "force_overshoot")
        return dict.fromkeys((*keys, "settle_time"))
    k, i = np.unravel_index(int(np.argmax(traj.force)), traj.force.shape)
    fd_max = np.abs(traj.force_desired).max(axis=0)
    ratio = float(np.max(traj.force.max(axis=0) / np.maximum(fd_max, 1e-12)))
    outside = force_error(traj) > SETTLE_BAND * max(float(fd_max.max()), 1e-12)
    last_out = np.flatnonzero(outside)
    if not last_out.size:
        settle: float | None = float(traj.t[0])
    elif last_out[-1] + 1 < len(traj):
        settle = float(traj.t[last_out[-1] + 1])
    else:
        settle = None
    return {
        "force_peak": float(traj.force[k, i]),
        "force_peak_time": float(traj.t[k]),
        "force_peak_ratio": ratio,
        "force_overshoot": max(0.0, ratio - 1.0),
        "settle_time": settle,
    }


def _worst(excess: np.ndarray) -> tuple[int, int] | None:
    """The sample and column of the largest positive ``excess`` (NaN: no limit), or None."""
    if not excess.size or not np.any(excess > 0.0):
        return None
    k, j = np.unravel_index(int(np.nanargmax(excess)), excess.shape)
    return int(k), int(j)


def limit_breach(traj: Trajectory) -> str:
    """Why a run's record breaks its limits (effort, joint range, force bound), or ``""``.

    A library run stops at the breach; a user's own loop (a
    [`Recorder`][hybridnn.studies.recorder.Recorder]) is checked here, so that neither reports
    ``ok`` beyond the arm's limits.
    """
    names = traj.meta.get("joint_names") or ()
    limits = _effort_limits(traj)
    if limits is not None:
        used = np.abs(traj.tau) / limits
        worst = _worst(used - (1.0 + 1e-9))
        if worst is not None:
            k, j = worst
            return (
                f"t = {traj.t[k]:.4f} s: torque {traj.tau[k, j]:.4g} N m on joint "
                f"{joint_label(names, j)} beyond its effort limit {limits[j]:g} N m "
                f"({used[k, j]:.0%} of it)"
            )
    table = run_joints(traj.meta, traj.q.shape[1])
    beyond = "" if table is None else joint_range_breach(table, traj.t, traj.q)
    if beyond:
        return beyond
    bound = traj.meta.get("max_force")
    if bound is not None and len(traj):
        worst = _worst(traj.force - np.asarray(bound, dtype=float))
        if worst is not None:
            k, i = worst
            return (
                f"t = {traj.t[k]:.4f} s: contact force {traj.force[k, i]:.4g} N beyond "
                f"its bound {np.atleast_1d(bound)[i]:.4g} N"
            )
    return ""


def joint_ranges(traj: Trajectory) -> list[dict[str, Any]] | None:
    """Per joint, its URDF range and what the run used of it (None: the joints are unknown).

    Each joint in its own coordinate (a continuous joint's angle, unwrapped): ``joint``,
    ``kind``, ``lower``/``upper`` (None without a range), ``min``/``max`` reached and
    ``margin``, the smallest distance to an end of the range (negative: beyond it) [rad or m].
    """
    table = run_joints(traj.meta, traj.q.shape[1])
    if table is None:
        return None
    reached = table.unwrapped(traj.q)
    reached = reached[np.isfinite(reached).all(axis=1)]  # a failed run's last state may be NaN
    rows = []
    for j, joint in enumerate(table):
        row = {"joint": joint.name, "kind": joint.kind, "lower": joint.lower, "upper": joint.upper}
        row.update(min=None, max=None, margin=None)
        if len(reached):
            lo, hi = float(reached[:, j].min()), float(reached[:, j].max())
            row.update(min=lo, max=hi)
            if joint.lower is not None and joint.upper is not None:
                row["margin"] = min(lo - joint.lower, joint.upper - hi)
        rows.append(row)
    return rows


def rms_window_start(traj: Trajectory, window_start: float | None = None) -> float:
    """Where a run's RMS window starts [s].

    ``window_start``, the run's own ``meta["window_start"]``, else a third of the run (a
    third of what ran, if shorter).
    """
    duration = float(traj.meta.get("duration", traj.t[-1] if len(traj) else 0.0))
    if window_start is None:
        window_start = traj.meta.get("window_start")
    start = duration / 3 if window_start is None else float(window_start)
    if len(traj) and start >= traj.t[-1]:  # a run shorter than the settling time
        start = float(traj.t[-1]) / 3
    return start


def _status(traj: Trajectory, force_rms: float, position_rms: float, fd: float) -> tuple[str, str]:
    """A run's status and its reason.

    Failed (its own, or a record beyond its limits), off target (far beyond the target,
    within its limits), or ok.
    """
    status, reason = traj.meta.get("status", "ok"), traj.meta.get("reason", "")
    breach = limit_breach(traj) if status != "failed" else ""
    if breach:
        return "failed", breach
    if status == "ok" and force_rms > OFF_TARGET_FORCE * max(fd, 1e-9):
        return "off-target", (
            f"force error RMS {force_rms:.3g} N is more than {OFF_TARGET_FORCE:.0%} of the "
            f"desired {fd:.3g} N"
        )
    if status == "ok" and position_rms > OFF_TARGET_POSITION:
        return "off-target", (
            f"position error RMS {1e3 * position_rms:.3g} mm is more than "
            f"{1e3 * OFF_TARGET_POSITION:g} mm"
        )
    return status, reason


def _weight_norm_max(d: dict[str, np.ndarray], n: int) -> float | None:
    """The largest Frobenius norm of the network's weights, None without a network."""
    norms = [d[k] for k in ("weight_norm_W", "weight_norm_V") if k in d]
    w = np.fmax(*norms) if len(norms) == 2 else np.full(n, np.nan)
    return float(np.nanmax(w)) if np.any(np.isfinite(w)) else None


def compute_metrics(
    traj: Trajectory, window_start: float | None = None, transient: float = 1.0
) -> dict[str, Any]:
    """The metrics of ``metrics.json``.

    Args:
        traj: A run.
        window_start: Start of the RMS window [s]; if omitted, the run's own
            ``meta["window_start"]`` (a scenario's ``settle``), else the last two thirds.
        transient: Time after which ``force_error_max`` is taken [s].

    Returns:
        ``status`` (``"ok"``, ``"failed"`` for a run that left its limits, stopped or
        recorded beyond them ([`limit_breach`][]), or ``"off-target"`` for a bounded run
        whose errors are far beyond its target: see [`OFF_TARGET_FORCE`][]), ``reason``,
        ``duration``, ``force_error_final``/``_rms``/``_max`` [N] (of ``abs(F - Fd)`` over
        every direction), ``force_error_rms_per_direction`` (one per plane) [N],
        ``position_error_final``/``_rms`` [m], ``torque_peak`` [N m],
        ``saturated_fraction`` (of the control steps), ``torque_rate_peak`` (the largest
        change of a torque from one control step to the next, per second) [N m/s],
        ``effort_used`` (the peak of ``|tau_j| / effort_j``; None without effort limits),
        ``joint_limits`` (per joint, its range and the part of it the run used:
        [`joint_ranges`][]),
        the peak force of the whole run ([`force_peak`][]),
        ``weight_norm_max`` (None without a network), ``condition_max``,
        ``damping_max``, ``wall_time`` [s], ``step_time`` (the controller's time per sampled
        step: p50, p99, p99.9, max [us] and the steps over 300 us and 1 ms; None where not
        timed: [`step_summary`][hybridnn.control.timing.step_summary]).
    """
    duration = float(traj.meta.get("duration", traj.t[-1] if len(traj) else 0.0))
    start = rms_window_start(traj, window_start)
    fe, pe = force_error(traj), position_error(traj)
    win = traj.t >= start
    after = traj.t >= min(transient, start)  # a run shorter than the transient: its window
    d = traj.diagnostics
    force_rms, position_rms = _rms(fe[win]), _rms(pe[win])
    fd = float(np.mean(np.abs(traj.force_desired[win]))) if win.any() else 0.0
    status, reason = _status(traj, force_rms, position_rms, fd)
    return {
        "case": traj.meta.get("case"),
        "status": status,
        "reason": reason,
        "duration": duration,
        "window_start": start,
        "simulated": float(traj.t[-1]) if len(traj) else 0.0,
        "force_error_final": float(fe[-1]) if len(fe) else None,
        "force_error_rms": force_rms,
        "force_error_rms_per_direction": [
            _rms(traj.force[win, i] - traj.force_desired[win, i])
            for i in range(traj.force.shape[1])
        ],
        "force_error_max": float(fe[after].max()) if after.any() else None,
        **force_peak(traj),
        "position_error_final": float(pe[-1]) if len(pe) else None,
        "position_error_rms": position_rms,
        "torque_peak": float(np.abs(traj.tau).max()) if len(traj) else None,
        "saturated_fraction": float(np.mean(traj.saturated)) if len(traj) else None,
        "torque_rate_peak": _torque_rate_peak(traj),
        "effort_used": _effort_used(traj),
        "joint_limits": joint_ranges(traj),
        "weight_norm_max": _weight_norm_max(d, len(traj)),
        "condition_max": _max(d.get("condition")),
        "damping_max": _max(d.get("damping")),
        "wall_time": traj.meta.get("wall_time"),
        "step_time": step_summary(d["step_time_us"]) if "step_time_us" in d else None,
    }
