"""The bounds a run stops at: torque, speed, weights, effort, contact force."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hybridnn._checks import positive
from hybridnn.control.references import profile_maxima
from hybridnn.model.robot import RobotModel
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
    """

    max_torque: float = 1e5
    max_weight_norm: float = 1e6
    max_velocity: float = 1e3
    effort: tuple[float, ...] | None = None
    max_force: tuple[float, ...] | None = None
    joint_names: tuple[str, ...] = ()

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
    """An arm's joint names, ranges (None off a vector space) and URDF efforts, JSON-able.

    What a run stores, so that
    [`hybridnn.simulation.metrics.limit_breach`][hybridnn.simulation.metrics.limit_breach] can check
    a record against them.
    """
    effort = robot.effort_bounds()
    vector_space = robot.nq == robot.nv
    return {
        "joint_names": robot.joint_names,
        "joint_limits": [_finite(robot.lower_limits), _finite(robot.upper_limits)]
        if vector_space
        else None,
        "effort_limits": None if effort is None else _finite(effort),
    }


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
