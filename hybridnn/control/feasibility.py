"""A task checked along its whole path before it starts: reach, singularity, effort, side.

[`check_task`][] follows the desired path with the arm's inverse kinematics (each
sample starting from the last one's configuration, from the start ``q0``) and refuses,
naming the first point and why:

- a point the tool cannot reach (or only past a joint limit);
- a point where the task Jacobian's smallest singular value is below the damping
  threshold of ``J+`` (a singularity: the law would hold there only damped);
- a joint whose effort limit is below what the task needs there: gravity ``G(q)``, the
  desired force ``J^T (n Fd)`` (Eq. 2) and the path's motion ``M q'' + C q'`` (with
  ``q' = J+ xd'`` and ``q'' = J+ (xd'' - J' q')``);
- a surface whose normal points toward the arm: the tool would push from the far side
  (a pose task whose tool would turn around, or a planar arm whose elbow is behind the
  surface; for a 3-D position task, whose tool orientation is free, a wrist behind the
  surface is a warning: the arm would pass through a solid surface).

It also checks that the desired path moves along the surface (its velocity has no
component along a normal). A scenario runs it before every run; a user's own loop can call
it with the same objects it gives the controller.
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
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import Surface

#: Time between two checked points of the path [s], and the most points checked.
SAMPLE_TIME = 0.02
MAX_SAMPLES = 400
#: A path point is singular where the task Jacobian's smallest singular value is below
#: this share of the damping threshold of ``J+`` (above it, the damping holds the torques).
SINGULAR_SHARE = 0.05
#: A path point counts as reached within this distance [m] (and this angle [rad]).
REACH_TOLERANCE = 1e-3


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
    vector_space = robot.nq == robot.nv
    mask = vector_space & np.isfinite(lo) & np.isfinite(hi)
    mid = np.where(mask, 0.5 * (lo + hi), 0.0)
    span = np.where(mask, hi - lo, 1.0)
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
        if vector_space and J.shape[0] < robot.nv:
            dq += (np.eye(robot.nv) - Jp @ J) @ (-0.05 * np.where(mask, (q - mid) / span, 0.0))
        step = float(np.linalg.norm(dq))
        if step > 0.2:
            dq *= 0.2 / step
        q = robot.integrate(q, dq)
        q = np.clip(q, lo, hi) if vector_space else q
    return q, float(np.linalg.norm(err))


def _wrong_side(robot: RobotModel, q: np.ndarray, surface: Surface) -> str:
    """Why the arm would push on a plane from its far side at ``q``, or ``""``.

    The tool pushes along the normal, so the joint behind it (the tool frame's parent
    joint, the first one up the chain at least 1 cm from the tool) lies on the free side.
    A normal that points toward the arm puts that joint more than half its distance to
    the tool into the surface; a normal along which the arm's wrist is beside the tool
    (a wall beside a hand pointing down) is not refused.
    """
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    tool = data.oMf[robot.frame_id].translation
    joint = model.frames[robot.frame_id].parentJoint
    while joint > 0 and np.linalg.norm(data.oMi[joint].translation - tool) < 0.01:
        joint = model.parents[joint]
    behind = data.oMi[joint].translation - tool
    reach = float(np.linalg.norm(behind))
    for i, plane in enumerate(surface.planes):
        into = float(plane.normal @ behind)
        if reach >= 0.01 and into > 0.5 * reach:
            which = f"plane {i + 1}'s normal" if surface.p > 1 else "the surface normal"
            return (
                f"{which} {np.round(plane.normal, 4).tolist()} points toward the arm: at the "
                f"start, joint {model.names[joint]!r} is {100 * into:.3g} cm into the surface "
                "behind the tool, so the tool would push from the surface's far side; the "
                "normal is the direction the tool pushes (into the surface, away from the "
                "arm): flip its sign"
            )
    return ""


def _turned_tool(robot: RobotModel, surface: Surface) -> str:
    """Why a pose task's tool would turn around to push along the normal, or ``""``.

    A pose task aligns the tool's z axis with the normals' mean; if the arm's reference
    posture has that axis pointing against it, the normal points toward the arm.
    """
    axis = robot.kinematics(robot.reference_configuration)[1][:, 2]
    mean = np.sum([pl.normal for pl in surface.planes], axis=0)
    mean = mean / max(float(np.linalg.norm(mean)), 1e-12)
    if float(axis @ mean) >= 0.0:
        return ""
    return (
        f"the surface normal {np.round(mean, 4).tolist()} points against the tool's axis "
        f"{np.round(axis, 3).tolist()} at the arm's reference posture: the arm would turn "
        "its tool around and push from the surface's far side; the normal is the direction "
        "the tool pushes (into the surface, away from the arm): flip its sign"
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


def _at(surface: Any, x: npt.ArrayLike) -> Any:
    """The surface near ``x``: a curved one's tangent plane there, else itself."""
    if not isinstance(surface, CurvedSurface):
        return surface
    given = np.asarray(x, dtype=float).ravel()[:3]
    point = np.zeros(3)
    point[: given.size] = given
    return surface.local(point)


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

    Returns:
        The checked samples.

    Raises:
        InfeasibleTaskError: naming the first point that fails and why, with a fix.
    """
    q = np.asarray(q0, dtype=float).copy()
    threshold = (damping or Damping()).threshold
    moving = getattr(orientation, "rotation", None)  # a rotation that follows the surface
    R = None if orientation is None or moving else np.asarray(orientation, dtype=float)
    rows = 2 if robot.task == "planar" else 3
    check_path_on_surface(motion_ref, surface, duration, robot.task)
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
        if k == 0:
            _check_side(robot, q, surface, pose=R is not None)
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


def _check_side(robot: RobotModel, q: np.ndarray, surface: Surface, pose: bool) -> None:
    """Refuse a start on the wrong side of the surface (a position task is warned instead)."""
    side = _turned_tool(robot, surface) if pose else ""
    behind = _wrong_side(robot, q, surface)
    if behind and robot.task == "position":  # the tool's orientation is free
        warnings.warn(
            behind.replace(
                "flip its sign",
                "flip its sign, or if the surface is "
                "solid use a pose task (the tool upright): the arm would pass through it",
            ),
            stacklevel=3,
        )
    side = side or (behind if robot.task != "position" else "")
    if side:
        raise InfeasibleTaskError(side, param="normal")


def _at_limits(robot: RobotModel, q: np.ndarray) -> str:
    if robot.nq != robot.nv:
        return ""
    lo, hi = robot.lower_limits, robot.upper_limits
    span = np.where(np.isfinite(hi - lo), hi - lo, np.inf)
    near = np.minimum(q - lo, hi - q) < 1e-3 * span
    names = [robot.joint_names[j] for j in np.flatnonzero(near)]
    return ", ".join(repr(n) for n in names)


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
