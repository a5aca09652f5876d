"""A task checked along its whole path before it starts: reach, singularity, effort, side.

[`check_task`][] follows the desired path with the arm's inverse kinematics (each
sample starting from the last one's configuration, from the start ``q0``) and refuses,
naming the first point and why:

- a point the tool cannot reach (or only past a joint limit);
- a point where the task Jacobian's smallest singular value is below 5 % of the damping
  threshold of ``J+`` (a singularity: the law would hold there only damped), or a path
  that moves from a start below the threshold itself (the damped ``J+`` would not follow
  it as it starts);
- a joint whose effort limit is below what the task needs there: gravity ``G(q)``, the
  desired force ``J^T (n Fd)`` (Eq. 2) and the path's motion ``M q'' + C q'`` (with
  ``q' = J+ xd'`` and ``q'' = J+ (xd'' - J' q')``);
- a start on the wrong side of the surface, judged at the start ``q0`` itself (not at
  the arm's reference posture): a pose task whose tool axis (``tool_axis``) is there more
  than 45 degrees from the normal the task puts it on (the arm would turn its tool first),
  or a start whose joint behind the tool lies inside the surface, so that the tool would
  reach it from its solid side (for a 3-D position task, whose tool orientation is free, a
  warning: the arm would pass through a solid surface). The advice keeps the task: a
  start posture on the free side, or another tool axis; never another normal.

It also checks that the desired path moves along the surface (its velocity has no
component along a normal) and, on a height map, stays over its grid (past the grid's
edge the spline's heights are invented). A scenario runs it before every run; a user's own
loop can call it with the same objects it gives the controller.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from hybridnn.control.decomposition import Damping
from hybridnn.control.references import Profile
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.curved import CurvedSurface
from hybridnn.model.ik import limited_velocity_rows
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import Surface
from hybridnn.model.tool_axis import (
    BEHIND,
    approach_axis,
    axis_of,
    joint_behind_tool,
    nearest_axis,
)

#: Time between two checked points of the path [s], and the most points checked.
SAMPLE_TIME = 0.02
MAX_SAMPLES = 400
#: A path point is singular where the task Jacobian's smallest singular value is below
#: this share of the damping threshold of ``J+`` (above it, the damping holds the torques).
SINGULAR_SHARE = 0.05
#: A path that moves less than this from its start [m] holds still.
MOVE_TOLERANCE = 1e-6
#: A path point counts as reached within this distance [m] (and this angle [rad]).
REACH_TOLERANCE = 1e-3
#: A pose task's start may have its tool axis at most this far from where the task puts
#: it [deg] (the controller turns it there first).
MAX_START_TURN = 45.0


class InfeasibleTaskError(ConfigurationError):
    """The task cannot be done along its path: the message names the point and the cause."""


@dataclass(frozen=True)
class TaskCheck:
    """What [`check_task`][] found along the path (it raised if anything failed).

    Attributes:
        t: Checked times [s].
        q: The configurations there ``(len(t), nq)``.
        smallest_singular_value: Of the task Jacobian at each point [m/rad].
        effort_used: Peak over the joints of ``|tau needed| / effort`` at each point
            (zeros without effort limits).
    """

    t: np.ndarray
    q: np.ndarray
    smallest_singular_value: np.ndarray
    effort_used: np.ndarray


def _track(
    robot: RobotModel, q: np.ndarray, target: np.ndarray, rotation: np.ndarray | None
) -> tuple[np.ndarray, float]:
    """Damped Gauss-Newton from ``q`` to the target; the configuration and the residual.

    A redundant arm's null space pulls toward the middle of the joint ranges, as a
    posture objective would, so that it does not run into a limit it could avoid.
    """
    model, data, fid = robot.model, robot.data, robot.frame_id
    lo, hi = robot.lower_limits, robot.upper_limits
    iq, iv = limited_velocity_rows(robot)  # the joints with a range (not a continuous one's)
    mid, span = 0.5 * (lo[iq] + hi[iq]), hi[iq] - lo[iq]
    rows = 2 if robot.task == "planar" else 3
    err = np.zeros(rows)
    for _ in range(60):
        J6 = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        oMf = data.oMf[fid]
        err = (oMf.translation - target)[:rows]
        J = J6[:rows]
        if rotation is not None:
            err = np.r_[err, pin.log3(oMf.rotation @ rotation.T)]
            J = J6
        if np.linalg.norm(err) < 0.01 * REACH_TOLERANCE:
            break
        Jp = J.T @ np.linalg.inv(J @ J.T + 1e-8 * np.eye(J.shape[0]))
        dq = -Jp @ err
        if iq.size and J.shape[0] < robot.nv:
            pull = np.zeros(robot.nv)
            pull[iv] = -0.05 * (q[iq] - mid) / span
            dq += (np.eye(robot.nv) - Jp @ J) @ pull
        step = float(np.linalg.norm(dq))
        if step > 0.2:
            dq *= 0.2 / step
        q = robot.integrate(q, dq)
        q[iq] = np.clip(q[iq], lo[iq], hi[iq])
    return q, float(np.linalg.norm(err))


def _wrong_side(robot: RobotModel, q: np.ndarray, surface: Surface) -> str:
    """Why the arm would push on a plane from its far side at ``q``, or ``""``.

    The tool pushes along the normal, so the joint behind it
    ([`joint_behind_tool`][hybridnn.model.tool_axis.joint_behind_tool]) lies on the free
    side. A start that puts that joint more than half its distance to the tool into the
    surface reaches the surface from its solid side; a normal along which the arm's wrist
    is beside the tool (a wall beside a hand pointing down) is not refused.
    """
    joint, behind, _ = joint_behind_tool(robot, q)
    reach = float(np.linalg.norm(behind))
    for i, plane in enumerate(surface.planes):
        into = float(plane.normal @ behind)
        if reach >= BEHIND and into > 0.5 * reach:
            which = f"plane {i + 1}'s normal" if surface.p > 1 else "the surface normal"
            return (
                f"at the start, joint {robot.model.names[joint]!r} is {100 * into:.3g} cm "
                f"into the surface behind the tool: {which} "
                f"{_shown(plane.normal)} is the direction the tool pushes "
                "(into the surface, away from the arm), so the arm would reach the surface "
                "from its solid side; start from a posture with the arm on the free side "
                "([robot] q0, or ik_seed for the inverse kinematics), or move the surface "
                "where the arm reaches its free side"
            )
    return ""


def _turned_tool(
    robot: RobotModel, q0: np.ndarray, surface: Surface, R: np.ndarray, tool_axis: str | None
) -> str:
    """Why a pose task's tool would turn around at the start ``q0``, or ``""``.

    The pose task puts the tool axis ``tool_axis`` (None: the axis of ``R`` nearest the
    normals' mean) where ``R`` has it, along the normal; a start whose axis is more than
    [`MAX_START_TURN`][hybridnn.control.feasibility.MAX_START_TURN] from there would turn
    the tool first.
    """
    mean = np.sum([pl.normal for pl in surface.planes], axis=0)
    mean = mean / max(float(np.linalg.norm(mean)), 1e-12)
    name = tool_axis if tool_axis is not None else nearest_axis(R, mean)[0]
    want = axis_of(R, name)
    rotation = robot.kinematics(q0)[1]
    axis = axis_of(rotation, name)
    turn = float(np.degrees(np.arccos(np.clip(axis @ want, -1.0, 1.0))))
    if turn <= MAX_START_TURN:
        return ""
    approach, _ = approach_axis(robot, q0)
    hint = (
        ""
        if approach == name
        else f", or name the axis the tool points along there: [robot] tool_axis = {approach!r}"
    )
    return (
        f"at the start, the tool's {name!r} axis {_shown(axis, 3)} is {turn:.0f} "
        f"deg from {_shown(want)}, where the pose task puts it (along the "
        f"surface normal {_shown(mean)}, the direction the tool pushes, into "
        f"the surface): the arm would first turn its tool by that much, more than "
        f"{MAX_START_TURN:g} deg; start from a posture whose {name!r} axis points into the "
        f"surface ([robot] q0, or ik_seed for the inverse kinematics){hint}"
    )


def check_path_on_surface(
    motion_ref: Profile, surface: Surface, duration: float, task: str
) -> None:
    """Refuse a desired path whose velocity leaves the surface (has a normal component).

    Raises:
        InfeasibleTaskError: naming the time, the plane and the normal speed.
    """
    rows = 2 if task == "planar" else 3
    for t in _times(duration):
        ref = motion_ref(t)
        rate = np.resize(np.asarray(ref.rate, dtype=float)[:rows], 3)
        if rows == 2:
            rate[2] = 0.0
        for i, plane in enumerate(_at(surface, ref.value).planes):
            off = float(plane.normal @ rate)
            if abs(off) > 1e-9 + 1e-6 * float(np.linalg.norm(rate)):
                which = f"plane {i + 1}" if surface.p > 1 else "the surface"
                raise InfeasibleTaskError(
                    f"the desired path leaves {which}: at t = {t:.3f} s it moves at {off:.3g} m/s "
                    "along the normal "
                    f"{np.round(plane.normal, 4).tolist()}; give a direction in the surface "
                    "(remove its normal component, e.g. with PlaneSurface.project)",
                    param="motion_ref",
                )


def check_path_on_domain(motion_ref: Profile, surface: Surface, duration: float) -> None:
    """Refuse a desired path that leaves where the surface is known (a height map's grid).

    The path's samples over ``duration`` (as [`check_task`][] takes them), the first off
    the surface's domain (its ``off_domain``), then bisection between it and the sample
    before (to 1e-6 s) for the time the path crosses the domain's edge. A plane, a
    sphere and a cylinder are known everywhere.

    Raises:
        InfeasibleTaskError: naming the time and the point where the path leaves it.
    """
    if not isinstance(surface, CurvedSurface):
        return
    times = _times(duration)

    def off(t: float) -> str:
        return surface.off_domain(_point(motion_ref(t).value))

    for k, t in enumerate(times):
        if not off(float(t)):
            continue
        before, after = (float(times[k - 1]), float(t)) if k else (float(t), float(t))
        while after - before > 1e-6:
            middle = 0.5 * (before + after)
            before, after = (before, middle) if off(middle) else (middle, after)
        where = _point(motion_ref(after).value)
        raise InfeasibleTaskError(
            f"the desired path leaves the surface at t = {after:.3f} s, at "
            f"{_shown(where)} m, {off(after)}; shorten the path (its duration "
            "or speed) or move it, or extend the surface",
            param="motion",
        )


def _shown(v: np.ndarray, digits: int = 4) -> list[float]:
    """A vector as a message shows it: rounded, without negative zeros."""
    return (np.round(np.asarray(v, dtype=float), digits) + 0.0).tolist()


def _point(x: npt.ArrayLike) -> np.ndarray:
    """A path value as a 3-D point (a planar path's z is 0)."""
    given = np.asarray(x, dtype=float).ravel()[:3]
    point = np.zeros(3)
    point[: given.size] = given
    return point


def _at(surface: Any, x: npt.ArrayLike) -> Any:
    """The surface near ``x``: a curved one's tangent plane there, else itself."""
    if not isinstance(surface, CurvedSurface):
        return surface
    return surface.local(_point(x))


def _times(duration: float) -> np.ndarray:
    n = int(min(MAX_SAMPLES, max(2, np.ceil(duration / SAMPLE_TIME) + 1)))
    return np.linspace(0.0, duration, n)


def check_task(
    robot: RobotModel,
    surface: Surface,
    force_ref: Profile,
    motion_ref: Profile,
    q0: npt.ArrayLike,
    duration: float,
    *,
    orientation: npt.ArrayLike | None = None,
    effort: npt.ArrayLike | None = None,
    damping: Damping | None = None,
    tool_axis: str | None = None,
) -> TaskCheck:
    """Check a task along its whole path before it starts (see the module docstring).

    Args:
        robot: The arm (its kinematics and dynamics as the controller knows them).
        surface: The surface.
        force_ref: Desired force profile [N] (one value per plane).
        motion_ref: Desired path ``t -> (xd, xd', xd'')`` [m].
        q0: Start configuration (on the surface, or off it for an approach).
        duration: How long the task runs [s].
        orientation: The desired tool rotation of a pose task ``(3, 3)``, or one that
            moves along the path (with a ``rotation(t)``: a
            [`NormalOrientation`][hybridnn.control.surface_path.NormalOrientation]).
        effort: Effort limit per joint [N m] (``inf`` for none); None: not checked.
        damping: The controller's damping of ``J+`` (its threshold marks a singularity).
        tool_axis: The tool axis a pose task puts along the normal (one of
            [`TOOL_AXES`][hybridnn.model.tool_axis.TOOL_AXES]); None: the axis of
            ``orientation`` nearest the normal at the path's start.

    Returns:
        The checked samples.

    Raises:
        InfeasibleTaskError: naming the first point that fails and why, with a fix.
    """
    start = np.asarray(q0, dtype=float).copy()
    q = start.copy()
    threshold = (damping or Damping()).threshold
    moving = getattr(orientation, "rotation", None)  # a rotation that follows the surface
    R = None if orientation is None or moving else np.asarray(orientation, dtype=float)
    rows = 2 if robot.task == "planar" else 3
    check_path_on_surface(motion_ref, surface, duration, robot.task)
    check_path_on_domain(motion_ref, surface, duration)
    times = _times(duration)
    qs, sv = np.zeros((times.size, robot.nq)), np.zeros(times.size)
    for k, t in enumerate(times):
        xd = np.resize(np.asarray(motion_ref(t).value, dtype=float), 3)
        if rows == 2:
            xd[2] = 0.0
        if moving is not None:
            R = moving(t)
        q, residual = _track(robot, q, xd, R)
        _check_reach(robot, q, t, xd[:rows], residual)
        sv[k] = _check_singularity(robot, q, t, xd[:rows], threshold)
        qs[k] = q
        if k == 0:  # from the real start, q0
            _check_side(robot, start, _at(surface, xd), R, tool_axis)
    _check_moving_start(robot, times, sv, motion_ref, threshold)
    used = np.zeros(times.size)
    if effort is not None:
        effort = np.asarray(effort, dtype=float)
        used = _check_effort(robot, surface, force_ref, motion_ref, times, qs, effort)
    return TaskCheck(times, qs, sv, used)


def _check_reach(
    robot: RobotModel, q: np.ndarray, t: float, xd: np.ndarray, residual: float
) -> None:
    """Refuse a path point the arm's inverse kinematics misses."""
    if residual <= REACH_TOLERANCE:
        return
    near = _at_limits(robot, q)
    why = f" ({near} at a joint limit)" if near else ""
    raise InfeasibleTaskError(
        f"the path leaves the reach of {robot.frame!r}: at t = {t:.3f} s the point "
        f"{np.round(xd, 4).tolist()} m is missed by {1e3 * residual:.3g} mm"
        f"{why}; shorten or move the path, or move the surface",
        param="motion",
    )


def _check_singularity(
    robot: RobotModel, q: np.ndarray, t: float, xd: np.ndarray, threshold: float
) -> float:
    """The task Jacobian's smallest singular value; a path point too near a singularity refused."""
    J = robot.task_kinematics(q, np.zeros(robot.nv))[0]
    smallest = float(np.linalg.svd(J, compute_uv=False)[-1])
    if smallest < SINGULAR_SHARE * threshold:
        raise InfeasibleTaskError(
            f"the path meets a singularity of {robot.frame!r}: at t = {t:.3f} s, at "
            f"{np.round(xd, 4).tolist()} m, the task Jacobian's smallest singular "
            f"value is {smallest:.3g}, below 5 % of the damping threshold "
            f"{threshold:g}; move the path away from the arm's reach boundary or its base axis",
            param="motion",
        )
    return smallest


def _check_moving_start(
    robot: RobotModel,
    times: np.ndarray,
    sv: np.ndarray,
    motion_ref: Profile,
    threshold: float,
) -> None:
    """Refuse a path that moves from a start in the damped zone of ``J+``.

    There the damped ``J+`` does not follow the path's rate: the position error it leaves
    goes into the force (the kinova round a ball, its wrist straight, smallest singular
    value 0.0087 against the threshold 0.02: the force to 1.5 Fd in 0.11 s). Holding still
    there is not refused.
    """
    if sv[0] >= threshold:
        return
    start = np.asarray(motion_ref(float(times[0])).value, dtype=float)
    moved = max(
        float(np.linalg.norm(np.asarray(motion_ref(float(t)).value, dtype=float) - start))
        for t in times
    )
    if moved <= MOVE_TOLERANCE:
        return
    raise InfeasibleTaskError(
        f"the path starts where {robot.frame!r} is near a singularity and moves: at t = "
        f"{times[0]:.3f} s the task Jacobian's smallest singular value is {sv[0]:.3g}, "
        f"below the damping threshold {threshold:g} of J+ (the damped J+ would not follow "
        "the path there); start elsewhere ([motion] start, [robot] ik_seed or q0) or hold "
        "still",
        param="motion",
    )


def _check_side(
    robot: RobotModel, q0: np.ndarray, surface: Surface, R: np.ndarray | None, tool_axis: str | None
) -> None:
    """Refuse a start on the wrong side of the surface (a position task is warned instead).

    Both from the start ``q0`` itself: a pose task's tool axis there (``_turned_tool``),
    the arm's side of the surface (``_wrong_side``).
    """
    side = "" if R is None else _turned_tool(robot, q0, surface, R, tool_axis)
    behind = _wrong_side(robot, q0, surface)
    if behind and robot.task == "position":  # the tool's orientation is free
        warnings.warn(
            f"{behind}; if the surface is solid, use a pose task (the tool upright): the arm "
            "would pass through it",
            stacklevel=3,
        )
    side = side or (behind if robot.task != "position" else "")
    if side:
        raise InfeasibleTaskError(side, param="normal")


def _at_limits(robot: RobotModel, q: np.ndarray) -> str:
    """The joints with a range that ``q`` puts at one of its ends, quoted and joined."""
    lo, hi = robot.lower_limits, robot.upper_limits
    iq, iv = limited_velocity_rows(robot)
    span = hi[iq] - lo[iq]
    near = np.minimum(q[iq] - lo[iq], hi[iq] - q[iq]) < 1e-3 * span
    return ", ".join(repr(robot.joint_names[j]) for j in iv[near])


def _check_effort(
    robot: RobotModel,
    surface: Surface,
    force_ref: Profile,
    motion_ref: Profile,
    times: np.ndarray,
    qs: np.ndarray,
    effort: np.ndarray,
) -> np.ndarray:
    """Peak share of the effort the task needs at each sample; refuse one beyond it.

    The motion's share is the path's own: ``q' = J+ xd'``, ``q'' = J+ (xd'' - J' q')``,
    torques ``M q'' + C q'`` (orientation rows held still), by RNEA.
    """
    rest = np.zeros(robot.nv)
    rows = 2 if robot.task == "planar" else 3
    used = np.zeros(times.size)
    for k, t in enumerate(times):
        q = qs[k]
        xd = motion_ref(t)
        normals = _at(surface, xd.value).task_normals(robot.task)  # (p, m)
        rate, accel = np.zeros(robot.m), np.zeros(robot.m)
        rate[:rows] = np.asarray(xd.rate, dtype=float)[:rows]
        accel[:rows] = np.asarray(xd.accel, dtype=float)[:rows]
        J = robot.task_kinematics(q, rest)[0]
        Jp = np.linalg.pinv(J)
        v = Jp @ rate
        Jdot = robot.task_kinematics(q, v)[1]
        a = Jp @ (accel - Jdot @ v)
        gravity = robot.terms(q, rest).G
        motion = robot.h(q, v, v, a) - gravity
        push = J.T @ (normals.T @ np.atleast_1d(force_ref(t).value))
        need = gravity + push + motion
        share = np.abs(need) / effort
        j = int(np.argmax(share))
        used[k] = share[j]
        if share[j] > 1.0:
            raise InfeasibleTaskError(
                f"joint {robot.joint_names[j]!r} needs {abs(need[j]):.3g} N m at t = {t:.3f} s "
                f"(gravity {gravity[j]:.3g}, force {push[j]:.3g}, motion {motion[j]:.3g}), "
                f"beyond its effort limit {effort[j]:.3g} N m; lower the force or the "
                "speed, move the path closer to the arm, or raise the limit",
                param="torque_limit",
            )
    return used
