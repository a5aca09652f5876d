"""The start and the bounds of a Cartesian controller's command: the paper's controller's own.

A baseline compared with the paper's controller should differ from it in its law, not in
how it starts or what bounds its command. [`Envelope`][] carries what
[`HybridController`][hybridnn.control.hybrid.HybridController] puts around its law
(``hybridnn.control.shaping``) in a form a task-space law takes:

- the soft start: over ``[t0, t0 + soft_start]`` what drives the law is scaled by the
  quintic ``s`` of [`soft_ramp`][hybridnn.control.shaping.soft_ramp], its damping left whole,
  as the paper's controller scales its reference velocity (``qr' <- s qr'``): the errors
  are ``s (x - xd)`` and ``x' - s xd'`` and the desired force ``F0 + s (Fd - F0)`` (``F0``
  the first step's force) ([`TaskState`][hybridnn.control.cartesian.TaskState]), so an arm
  at rest starts from the torque that holds it;
- the touch cap ([`TouchCap`][hybridnn.control.shaping.TouchCap]'s speeds and latch):
  toward each plane the speed into it is held below ``sqrt(v_t^2 + 2 a g)`` in free space
  (``g`` the gap) and below ``v_t`` in the loading after a touch from free space, until
  the force is within ``k v_t / release_rate`` of ``Fd``; the task force's push along the
  normal is limited to ``F + D_n (cap - n . x')`` ([`touch_limited`][], ``F`` the measured
  force, ``D_n`` the law's damping along the normal), so the push beyond the contact's
  reaction fades as the speed nears the cap;
- the torque limit and the torque-rate limit from the torque that held the arm
  ([`CommandLimits`][hybridnn.control.shaping.CommandLimits]).

The run's own bounds (the force bound, the efforts, the joint ranges) are the simulator's
and the same for every controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hybridnn._checks import positive
from hybridnn.control.shaping import BRAKING, TOUCH_SPEED
from hybridnn.control.tuning import arm_defaults, default_rate
from hybridnn.model.robot import RobotModel

if TYPE_CHECKING:
    from hybridnn.control.hybrid import HybridController


@dataclass(frozen=True, eq=False)
class Envelope:
    """What a Cartesian controller's command starts from and is bounded by.

    ``Envelope()`` is none of it: the bare law.

    Attributes:
        soft_start: Ramp time of the references [s] (0: none).
        touch_speed: The largest speed into a plane at the first touch [m/s] (None: no
            cap).
        braking: The deceleration of the approach [m/s^2].
        release_rate: The loading's cap lets go once ``release_rate (Fd - F) <= k v_t``
            (``k`` the plane's stiffness): the paper's controller's ``lambda`` [1/s].
        torque_limit: The command's saturation per joint [N m] (None: none).
        torque_rate_limit: The largest change of the command per second, per joint
            [N m/s] (None: none); sampled steps only.
        held: The torque that holds the arm at the start [N m]: the rate limit's first
            reference (None: the first command is not rate-limited).
    """

    soft_start: float = 0.0
    touch_speed: float | None = None
    braking: float = BRAKING
    release_rate: float = 1.0
    torque_limit: np.ndarray | None = None
    torque_rate_limit: np.ndarray | None = None
    held: np.ndarray | None = None

    def __post_init__(self) -> None:
        """Check the times and speeds.

        Raises:
            ConfigurationError: for a negative soft start, or a touch speed, braking or
                release rate that is not positive.
        """
        positive(self.soft_start, "soft_start", allow_zero=True)
        if self.touch_speed is not None:
            positive(self.touch_speed, "touch_speed")
        positive(self.braking, "braking")
        positive(self.release_rate, "release_rate")

    @classmethod
    def of(cls, hybrid: HybridController) -> Envelope:
        """The envelope of a paper's controller: its soft start, touch cap and limits."""
        lim = hybrid.limits
        return cls(
            soft_start=float(hybrid.soft_start),
            touch_speed=hybrid.touch.speed,
            braking=hybrid.touch.braking,
            release_rate=float(hybrid.lam),
            torque_limit=lim.torque_limit,
            torque_rate_limit=lim.torque_rate_limit,
            held=lim.held,
        )

    @classmethod
    def derived(cls, robot: RobotModel, q0: np.ndarray, period: float, p: int) -> Envelope:
        """The paper's controller's defaults for this arm, start and control period.

        The soft start and the torque-rate limit of
        [`arm_defaults`][hybridnn.control.tuning.arm_defaults], the default touch speed and
        braking, the URDF's efforts as the torque limit, the model's gravity at ``q0`` as
        the held torque, ``lambda = k`` (the defaults of
        [`HybridController`][hybridnn.control.hybrid.HybridController]).
        """
        d = arm_defaults(robot, q0, period, p=p, force_max=0.0)
        return cls(
            soft_start=d.soft_start,
            touch_speed=TOUCH_SPEED,
            braking=BRAKING,
            release_rate=default_rate(period),
            torque_limit=robot.effort_bounds(),
            torque_rate_limit=d.torque_rate_limit,
            held=robot.terms(q0, np.zeros(robot.nv)).G,
        )


def cap_speeds(
    gaps: np.ndarray,
    speeds: np.ndarray,
    force: np.ndarray,
    armed: np.ndarray,
    touch_speed: float,
    braking: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The largest speed into each plane [m/s] (``inf``: no cap) and its rate [m/s^2].

    As the touch cap sets it: in contact, ``touch_speed`` while armed (the loading after a
    touch from free space); off it, ``sqrt(touch_speed^2 + 2 braking gap)`` unless at rest
    on the surface, falling at ``braking speed / cap`` as the gap closes.

    Args:
        gaps: The gap to each plane as the controller knows it [m] (>= 0).
        speeds: The tool's speed into each plane ``n . x'`` [m/s].
        force: The measured force per plane [N].
        armed: Per plane, 1 while the loading after a touch is capped.
        touch_speed: ``v_t`` [m/s].
        braking: ``a`` [m/s^2].
    """
    caps = np.full(gaps.size, math.inf)
    rates = np.zeros(gaps.size)
    for i in range(gaps.size):
        if force[i] > 0.0:
            if armed[i]:
                caps[i] = touch_speed
        elif gaps[i] > 0.0 or armed[i]:
            caps[i] = math.sqrt(touch_speed * touch_speed + 2.0 * braking * gaps[i])
            rates[i] = -braking * speeds[i] / caps[i] if gaps[i] > 0.0 else 0.0
    return caps, rates


def touch_limited(
    f: np.ndarray,
    normals: np.ndarray,
    force: np.ndarray,
    speed: np.ndarray,
    caps: tuple[np.ndarray, np.ndarray],
    damping: np.ndarray,
    inertia: np.ndarray,
) -> tuple[np.ndarray, bool]:
    """The task force ``f``, its push along each normal within the touch cap's speed.

    The push is at most ``F + Lambda_n cap' + D_n (cap - n . x')``: beyond the contact's
    reaction ``F`` (none in free space) and the force that slows the tool as the cap
    falls, it fades as the speed nears its cap and brakes above it, so that along the
    normal ``Lambda_n (x'' - cap') = -D_n (n . x' - cap)`` wherever the cap binds.

    Args:
        f: The law's task force ``(nx,)`` [N] (its translational rows).
        normals: The planes' normals ``(p, nx)``.
        force: The measured force per plane ``(p,)`` [N].
        speed: The tool's speed into each plane ``n . x'`` [m/s].
        caps: The largest speed into each plane [m/s] and its rate ([`cap_speeds`][]).
        damping: ``D_n`` per plane [N s/m].
        inertia: ``Lambda_n``, the task inertia along each normal [kg].

    Returns:
        The limited force ``(nx,)`` (unchanged where no cap binds), and whether a cap bound.
    """
    cap, cap_rate = caps
    push = normals @ f
    bounded = np.isfinite(cap)
    allowed = force + inertia * cap_rate + damping * (np.where(bounded, cap, 0.0) - speed)
    cut = np.where(bounded, np.minimum(allowed - push, 0.0), 0.0)
    if not np.any(cut):
        return f, False
    return f + normals.T @ np.linalg.solve(normals @ normals.T, cut), True
