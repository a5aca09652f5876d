"""The bounds a run is held to: torque, speed, weights, effort, joint range, contact force."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hybridnn._checks import positive
from hybridnn.control.references import profile_maxima
from hybridnn.model.joints import JointTable
from hybridnn.model.robot import RobotModel
from hybridnn.simulation.collisions import LinkClearance
from hybridnn.simulation.faults import LinkRun
from hybridnn.simulation.kernels import (
    BREACH_EFFORT,
    BREACH_NAN,
    BREACH_SPEED,
    BREACH_TORQUE,
    breach,
)


@dataclass(frozen=True)
class SafetyLimits:
    """A run stops (status "failed") when it leaves these bounds.

    Attributes:
        max_torque: Largest allowed torque magnitude [N m].
        max_weight_norm: Largest allowed Frobenius norm of a weight matrix.
        max_velocity: Largest allowed joint speed [rad/s].
        effort: Per-joint effort limits [N m] (a URDF's), or None: a command beyond them
            stops the run, so a run reported ``ok`` never commanded more.
        max_force: Largest allowed contact force per force direction [N] (a scenario's
            default: [`FORCE_BOUND`][] times the largest desired force), or None: a
            run whose force goes beyond it stops, as a real arm's collision reflex would.
        joint_names: Names of the joints, for the messages (default: 1, 2, ...).
        workpiece: The arm's links checked against the workpiece, or None: a link inside
            it stops the run ([`hybridnn.simulation.collisions`][]).
    """

    max_torque: float = 1e5
    max_weight_norm: float = 1e6
    max_velocity: float = 1e3
    effort: tuple[float, ...] | None = None
    max_force: tuple[float, ...] | None = None
    joint_names: tuple[str, ...] = ()
    workpiece: LinkClearance | None = None

    def __post_init__(self) -> None:
        positive(self.max_torque, "max_torque")
        positive(self.max_weight_norm, "max_weight_norm")
        positive(self.max_velocity, "max_velocity")
        if self.effort is not None:
            for i, e in enumerate(self.effort):
                if e != math.inf:  # a joint without a limit
                    positive(e, f"effort[{i}]")
        for i, f in enumerate(self.max_force or ()):
            positive(f, f"max_force[{i}]")

    def joint(self, j: int) -> str:
        """Joint ``j``'s name (its number from 1 if the names are not known)."""
        return joint_label(self.joint_names, j)


def joint_label(names: Sequence[str], j: int) -> str:
    """Joint ``j`` as a message names it: ``'name'``, or its number from 1 without names."""
    return repr(names[j]) if j < len(names) else str(j + 1)


#: A scenario's default force bound: this many times the largest desired force.
FORCE_BOUND = 1.5


def derived_max_force(force_ref: Any) -> tuple[float, ...]:
    """The default force bound per direction [N]: ``FORCE_BOUND`` times its largest ``Fd``.

    ``force_ref`` is a force profile; one without ``maxima`` (a user's own callable) is
    bounded by its value at ``t = 0``.
    """
    return tuple(FORCE_BOUND * float(f) for f in profile_maxima(force_ref))


def _finite(values: np.ndarray) -> list[float | None]:
    """JSON-able limits: None where a joint has none."""
    return [float(v) if math.isfinite(v) else None for v in values]


def arm_limits(robot: RobotModel) -> dict[str, Any]:
    """An arm's joints, their ranges and URDF efforts, JSON-able, per joint.

    ``joint_names``; ``joint_limits``: ``[lower, upper]``, one entry per joint in its own
    coordinate (None where a joint has no range: a continuous one); ``effort_limits``; and
    ``joints``: the [`JointTable`][hybridnn.model.joints.JointTable]'s rows (kind, place in
    ``q``), so that a record of ``q`` is read per joint. What a run stores, so that
    [`hybridnn.simulation.metrics.limit_breach`][hybridnn.simulation.metrics.limit_breach] can check
    a record against them.
    """
    effort = robot.effort_bounds()
    table = robot.joints
    return {
        "joint_names": table.names,
        "joint_limits": [[j.lower for j in table], [j.upper for j in table]],
        "effort_limits": None if effort is None else _finite(effort),
        "joints": table.to_dict(),
    }


def run_joints(meta: dict[str, Any], nq: int) -> JointTable | None:
    """The joint table a run stored, or the one its older record implies, or None.

    A run stores ``joints`` ([`arm_limits`][]); one saved before that has per-entry ranges
    of ``q`` (``joint_limits`` of ``nq`` entries, a vector-space arm), read as joints whose
    coordinates are ``q`` itself.
    """
    rows = meta.get("joints")
    if rows:
        table = JointTable.from_dict(rows)
        return table if table.nq == nq else None
    ranges, names = meta.get("joint_limits"), list(meta.get("joint_names") or ())
    if ranges is None or len(ranges) != 2 or len(ranges[0]) != nq:
        return None
    names = names if len(names) == nq else [str(i + 1) for i in range(nq)]
    return JointTable.from_ranges(names, ranges[0], ranges[1])


#: A joint this far past an end of its range [rad or m] is beyond it (the integrator's
#: rounding at a limit is not).
RANGE_TOLERANCE = 1e-6


def joint_range_breach(table: JointTable, t: np.ndarray, q: np.ndarray) -> str:
    """The first joint a record ``q`` ``(N, nq)`` takes beyond its URDF range, or empty.

    Each joint is read in its own coordinate ([`JointTable.positions`][
    hybridnn.model.joints.JointTable.positions]): a continuous joint has no range; a
    revolute or prismatic one beyond an end by more than [`RANGE_TOLERANCE`][] breaks it.
    The message names the joint, the time it left its range, and how deep it went.
    """
    if not len(t) or not table.bounded.any():
        return ""
    positions = table.positions(q)
    beyond = table.excess(positions)
    over = np.nan_to_num(beyond, nan=-np.inf) > RANGE_TOLERANCE
    if not over.any():
        return ""
    k = int(np.flatnonzero(over.any(axis=1))[0])
    j = int(np.nanargmax(np.where(over[k], beyond[k], np.nan)))
    deepest = int(np.nanargmax(beyond[:, j]))
    joint, unit = table[j], table[j].unit
    ends = f"[{table.lower[j]:.4g}, {table.upper[j]:.4g}] {unit}"
    return (
        f"t = {t[k]:.4f} s: joint {joint.name!r} at {positions[k, j]:.4g} {unit} is beyond "
        f"its limit {ends}; deepest {positions[deepest, j]:.4g} {unit} "
        f"({beyond[deepest, j]:.3g} {unit} beyond) at t = {t[deepest]:.4f} s"
    )


_NO_EFFORT = np.zeros(0)


def step_breach(
    q: np.ndarray,
    v: np.ndarray,
    fault: str,
    tau: np.ndarray,
    monitored: dict[str, float],
    limits: SafetyLimits,
    effort: np.ndarray | None,
) -> str:
    """Why a step's end state, command or weights stop the run (empty: they do not).

    ``fault`` is the controller's own reason to stop (its sensor, say), first.
    """
    if fault:
        return fault
    code, j, value = breach(
        q,
        v,
        tau,
        _NO_EFFORT if effort is None else effort,
        limits.max_torque,
        limits.max_velocity,
    )
    if code == BREACH_NAN:
        return "NaN in the state or the torques"
    if code == BREACH_TORQUE:
        return f"torque {value:.3g} N m beyond {limits.max_torque:g}"
    if code == BREACH_EFFORT and effort is not None:
        return (
            f"torque {value:.4g} N m on joint {limits.joint(j)} beyond its effort limit "
            f"{effort[j]:g} N m"
        )
    if code == BREACH_SPEED:
        return f"joint speed {value:.3g} rad/s beyond {limits.max_velocity:g}"
    for name, value in monitored.items():
        if not math.isfinite(value) or value > limits.max_weight_norm:
            return f"{name.replace('_', ' ')} {value:.3g} beyond {limits.max_weight_norm:g}"
    return ""


def force_breach(
    force: np.ndarray, max_force: np.ndarray | None, run: LinkRun | None, k: int
) -> str:
    """The force bound a contact force breaks, or the misses that stop the arm, or empty."""
    if run is not None and k == run.stop:
        return f"{run.max_missed} control cycles missed in a row (a real arm stops)"
    if max_force is None or not np.any(force > max_force):
        return ""
    i = int(np.argmax(force - max_force))
    return f"contact force {force[i]:.4g} N beyond its bound {max_force[i]:.4g} N"
