"""Inverse kinematics for the start configuration: put the tool on the surface.

Damped least squares (Levenberg-Marquardt) on the Pinocchio model, for the tool
position and, for a pose task, the tool orientation; a null-space pull toward the
middle of the joint range keeps the solution away from joint limits (the joints with a
range: a continuous joint's cosine and sine are none). Several seeds are tried (the given
one first, else the reference posture, then seeded random ones around it); the first
solution within tolerance and with a margin to every joint limit wins. A pose task's
target names the tool axis it puts along the normal
([`hybridnn.model.tool_axis`][hybridnn.model.tool_axis]); a start it cannot reach says
which axis, and which one the tool points along if that is another.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from hybridnn._checks import vector
from hybridnn.exceptions import HybridNNError
from hybridnn.model.robot import RobotModel
from hybridnn.model.tool_axis import approach_axis, axis_of

log = logging.getLogger(__name__)


class UnreachableStartError(HybridNNError):
    """No configuration puts the tool at the requested start pose."""


@dataclass(frozen=True)
class IKResult:
    """A solved start configuration.

    Attributes:
        q: Configuration ``(nq,)``.
        position_error: Remaining tool position error [m].
        orientation_error: Remaining orientation error [rad] (0 without a target rotation).
        limit_margin: Smallest distance to a joint limit, as a fraction of that joint's range.
        iterations: Iterations of the successful seed.
    """

    q: np.ndarray
    position_error: float
    orientation_error: float
    limit_margin: float
    iterations: int


def _limited(robot: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Finite lower/upper limits of the one-coordinate joints, as (mask, lower, upper) on q.

    A continuous joint's two coordinates (its angle's cosine and sine) have no limit: the
    bounds Pinocchio gives them (about +-1) are the unit circle's, not a range.
    """
    lo, hi = robot.lower_limits, robot.upper_limits
    mask = np.isfinite(lo) & np.isfinite(hi) & (hi - lo < 1e3) & (hi > lo)
    one = np.zeros(robot.nq, dtype=bool)
    for joint in robot.model.joints[1:]:
        if joint.nq == 1 and joint.nv == 1:
            one[joint.idx_q] = True
    return mask & one, lo, hi


def limited_velocity_rows(robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """The limited joints' entries of ``q`` and the matching entries of ``q'``.

    ``q[iq]`` of the one-coordinate joints with a finite range (as ``_limited``'s mask),
    ``q'[iv]`` theirs: a pull toward mid-range in ``q`` is ``dq[iv]`` in the tangent space.
    """
    mask = _limited(robot)[0]
    iq, iv = [], []
    for joint in robot.model.joints[1:]:
        if joint.nq == 1 and mask[joint.idx_q]:
            iq.append(joint.idx_q)
            iv.append(joint.idx_v)
    return np.array(iq, dtype=int), np.array(iv, dtype=int)


def limit_margin(robot: RobotModel, q: np.ndarray) -> float:
    """Smallest distance of ``q`` to a joint limit as a fraction of the joint range."""
    mask, lo, hi = _limited(robot)
    if not mask.any():
        return 0.5
    span = hi[mask] - lo[mask]
    return float(np.min(np.minimum(q[mask] - lo[mask], hi[mask] - q[mask]) / span))


def _joints_near_limits(robot: RobotModel, q: np.ndarray, min_margin: float) -> list[str]:
    """The joints whose value in ``q`` is within ``min_margin`` of their range's ends."""
    mask, lo, hi = _limited(robot)
    near = mask & (np.minimum(q - lo, hi - q) < min_margin * np.where(mask, hi - lo, 1.0))
    names = []
    for jid in range(1, robot.model.njoints):
        joint = robot.model.joints[jid]
        if near[joint.idx_q : joint.idx_q + joint.nq].any():
            names.append(robot.model.names[jid])
    return names


def _descend(
    robot: RobotModel,
    q: np.ndarray,
    residual: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    limits: tuple[np.ndarray, ...],
    tolerance: float,
    max_iterations: int,
) -> tuple[np.ndarray, int]:
    """Levenberg-Marquardt from ``q`` until the residual is below ``tolerance``.

    Far from the target the pull toward mid-range (inside the null space) keeps the
    solution away from the joint limits; near it pure Gauss-Newton steps polish the
    residual. ``limits`` is ``(mask, lo, hi, mid, span)`` of the limited joints.
    """
    mask, lo, hi, mid, span = limits
    iq, iv = limited_velocity_rows(robot)
    it = 0
    while it < max_iterations:
        err, J = residual(q)
        if np.linalg.norm(err) < tolerance:
            break
        it += 1
        lam = 1e-10 + 1e-2 * float(err @ err)
        Jp = J.T @ np.linalg.inv(J @ J.T + lam * np.eye(J.shape[0]))
        dq = -Jp @ err
        if iq.size and np.linalg.norm(err) > 1e-4:
            pull = np.zeros(robot.nv)
            pull[iv] = -0.1 * (q[iq] - mid[iq]) / span[iq] ** 2
            dq += (np.eye(robot.nv) - Jp @ J) @ pull
        step = np.linalg.norm(dq)
        if step > 0.3:
            dq *= 0.3 / step
        q = robot.integrate(q, dq)
        q = np.where(mask, np.clip(q, lo, hi), q)
    return q, it


def _unreachable(
    robot: RobotModel,
    best: tuple[float, np.ndarray],
    what: str,
    min_margin: float,
    tolerance: float,
    seeds: int,
    hint: str,
) -> UnreachableStartError:
    """Why no seed gave a start: a gripper's joints at a limit, or the target out of reach."""
    if best[0] < 1e3 * tolerance:  # reached, but too close to a joint limit
        stuck = _joints_near_limits(robot, best[1], min_margin)
        if stuck:
            names = ", ".join(repr(n) for n in stuck)
            return UnreachableStartError(
                f"{robot.frame!r} reaches the start {what}, but "
                f"joint(s) {names} stay within {min_margin:.0%} of a limit; if they are a "
                f"gripper's, lock them: [robot] locked_joints = [{names}]; else give "
                f"[robot] ik_seed or q0 near a start away from the limits{hint}"
            )
    return UnreachableStartError(
        f"cannot put {robot.frame!r} at the start {what}, "
        f"with {min_margin:.0%} margin to the joint limits: best residual {best[0]:.3g} "
        f"after {seeds} seeds; move the surface or the path start, or give [robot] q0{hint}"
    )


def _target(
    robot: RobotModel,
    target: np.ndarray,
    rotation: np.ndarray | None,
    tool_axis: str | None,
    seed: np.ndarray,
) -> tuple[str, str]:
    """What the start asks, in words, and a hint: the axis the tool points along, if other."""
    where = f"{target.round(4).tolist()}"
    if rotation is None:
        return f"position {where}", ""
    if tool_axis is None:
        return f"pose (position and orientation) {where}", ""
    normal = (np.round(axis_of(rotation, tool_axis), 4) + 0.0).tolist()
    what = f"pose: position {where} m, the tool's {tool_axis!r} axis along {normal}"
    approach, _ = approach_axis(robot, seed)
    if approach == tool_axis:
        return what, ""
    return what, (
        f", or put the axis the tool points along (away from its wrist) on the normal: "
        f"[robot] tool_axis = {approach!r}"
    )


def solve_start(
    robot: RobotModel,
    position: npt.ArrayLike,
    rotation: npt.ArrayLike | None = None,
    *,
    seed_configuration: npt.ArrayLike | None = None,
    tolerance: float = 1e-6,
    min_margin: float = 0.02,
    seeds: int = 20,
    max_iterations: int = 300,
    rng_seed: int = 0,
    tool_axis: str | None = None,
) -> IKResult:
    """A configuration whose tool point is at ``position`` (and tool rotation ``rotation``).

    Args:
        robot: The arm.
        position: Target tool position in the world [m] (a 2-vector for planar arms).
        rotation: Target tool rotation ``(3, 3)``, or None for position only.
        seed_configuration: First seed; the robot's reference configuration if omitted.
        tolerance: Position [m] and orientation [rad] tolerance.
        min_margin: Required distance to every joint limit, as a fraction of its range.
        seeds: Number of seeds to try.
        max_iterations: Iterations per seed.
        rng_seed: Seed of the random seeds.
        tool_axis: Which tool axis ``rotation`` puts along the surface normal (one of
            [`TOOL_AXES`][hybridnn.model.tool_axis.TOOL_AXES]): named in the error.

    Raises:
        UnreachableStartError: if no seed converges with the required margin; the
            message gives the best residual found.
    """
    target = np.asarray(position, dtype=float).ravel()
    if target.shape == (2,):
        target = np.r_[target, 0.0]
    target = vector(target, 3, "position")
    R_target = None if rotation is None else np.asarray(rotation, dtype=float)
    model, data, fid = robot.model, robot.model.createData(), robot.frame_id
    mask, lo, hi = _limited(robot)
    mid = np.where(mask, 0.5 * (lo + hi), 0.0)
    span = np.where(mask, hi - lo, 1.0)
    rng = np.random.default_rng(rng_seed)
    first = (
        robot.reference_configuration
        if seed_configuration is None
        else vector(seed_configuration, robot.nq, "seed_configuration")
    )
    planar = robot.task == "planar"

    def residual(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        J6 = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        oMf = data.oMf[fid]
        err_p = oMf.translation - target
        if R_target is not None:
            return np.r_[err_p, pin.log3(oMf.rotation @ R_target.T)], J6
        if planar:
            return err_p[:2], J6[:2]
        return err_p, J6[:3]

    best: tuple[float, np.ndarray] | None = None
    for attempt in range(seeds):
        if attempt == 0:
            q = first.copy()
        else:
            q = robot.integrate(first, rng.uniform(-1.2, 1.2, robot.nv))
            q = np.where(mask, np.clip(q, lo + 0.1 * span, hi - 0.1 * span), q)
        q, it = _descend(robot, q, residual, (mask, lo, hi, mid, span), tolerance, max_iterations)
        pin.framesForwardKinematics(model, data, q)
        oMf = data.oMf[fid]
        e_p = float(np.linalg.norm(oMf.translation - target))
        e_r = (
            0.0 if R_target is None else float(np.linalg.norm(pin.log3(oMf.rotation @ R_target.T)))
        )
        margin = limit_margin(robot, q)
        score = e_p + e_r
        if best is None or score < best[0]:
            best = (score, q.copy())
        if e_p < tolerance and e_r < tolerance and margin >= min_margin:
            log.info("start found from seed %d after %d iterations", attempt, it)
            return IKResult(q, e_p, e_r, margin, it)
    assert best is not None
    what, hint = _target(robot, target, R_target, tool_axis, first)
    raise _unreachable(robot, best, what, min_margin, tolerance, seeds, hint)
