"""The bounds a run stops at: torque, speed, weights, effort, contact force."""

from __future__ import annotations

import math
from dataclasses import dataclass

from hybridnn._checks import positive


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
            default: :data:`FORCE_BOUND` times the largest desired force), or None: a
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
        return repr(self.joint_names[j]) if j < len(self.joint_names) else str(j + 1)


#: A scenario's default force bound: this many times the largest desired force.
FORCE_BOUND = 1.5
