"""What a scenario asks of its arm, without a plant: the arm, the surface, the start, the path.

[`scenario_task`][] reads it from a scenario (the conventions of a run: the path starts
at ``[motion] start``, else at the tool point of ``[robot] q0``, of ``ik_seed`` or of the
reference posture, the first given, projected on the surface; a pose task puts the tool
axis ``[robot] tool_axis`` along the normals' mean, its other axes as close as they can
be to theirs at ``q0``, else at the reference posture; without ``q0`` the start posture
is found by inverse kinematics from ``ik_seed``, ``[faults] start_offset`` back from the
surface), so a user's own loop can start where a run would and follow the same path::

    task = scenario_task(load_scenario("examples/panda_table_circle.toml"))
    task.q0, task.motion(t).value, task.orientation
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hybridnn._checks import vector
from hybridnn.control.references import ForceProfiles, Profile, Sinusoid
from hybridnn.exceptions import (
    ConfigurationError,
    InvalidFrameError,
    InvalidJointError,
    RobotLoadError,
    ScenarioError,
)
from hybridnn.model.arms import PLANAR_GRAVITY, robots_dir
from hybridnn.model.curved import CurvedSurface
from hybridnn.model.ik import solve_start
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import Surface
from hybridnn.model.tool_axis import TOOL_AXIS, tool_rotation
from hybridnn.scenarios.motions import motion_profile
from hybridnn.scenarios.scenario import Scenario, blame
from hybridnn.scenarios.surfaces import mean_normal, scenario_force, scenario_surface

#: The arms shipped with the package (``[robot] urdf``).
SHIPPED = {"two_link_planar", "three_link_planar"}


@dataclass(frozen=True)
class ScenarioTask:
    """A scenario's task as a run sees it.

    Attributes:
        robot: The arm.
        surface: The surface (as the plant has it).
        force: The desired force profile ``t -> (Fd, Fd', Fd'')`` [N].
        motion: The desired path ``t -> (xd, xd', xd'')`` [m].
        q0: The start configuration.
        path_start: Where the path starts on the surface [m] ``(3,)``.
        orientation: The desired tool rotation of a pose task ``(3, 3)``, else None.
        tool_axis: The tool axis a pose task puts along the normal (``[robot] tool_axis``).
    """

    robot: RobotModel
    surface: Surface
    force: Sinusoid | ForceProfiles
    motion: Profile
    q0: np.ndarray
    path_start: np.ndarray
    orientation: np.ndarray | None
    tool_axis: str = TOOL_AXIS


def scenario_task(scenario: Scenario) -> ScenarioTask:
    """The arm, surface, desired force and path, start posture and tool rotation of a run.

    Raises:
        ScenarioError: naming the key, for an arm that does not load, a normal a planar
            task cannot have, more planes than task rows, an unreachable start, a force
            profile that pulls, or a given ``q0`` far off the surface.
    """
    with blame(scenario, "robot"):
        robot = _named_robot(scenario)
    surface = scenario_surface(scenario)
    with blame(scenario, "surface"):
        nx = 2 if robot.task == "planar" else 3
        for plane in surface.planes:
            plane.task_normal(robot.task)  # a planar task refuses a normal out of the x-y plane
        if surface.p > robot.m:
            raise ConfigurationError(
                f"{surface.p} force directions on a {robot.task!r} task of {robot.m} rows: "
                "at most one plane per task row",
                param="normal",
            )
    if isinstance(surface, CurvedSurface):  # its one plane: the tangent at the path's start
        with blame(scenario, "motion"):
            surface = surface.with_anchor(_path_start(scenario, robot, surface))
    with blame(scenario, "robot", "motion", "faults"):
        q0, start, Rd = _start(scenario, robot, surface, nx)
    with blame(scenario, "motion"):
        motion = motion_profile(scenario.motion, start, surface, nx)
    force = scenario_force(scenario, surface.p)
    with blame(scenario, "force"):
        if force.minimum < 0.0:  # a push-only contact cannot pull
            raise ConfigurationError(
                f"Fd = desired + amplitude sin(omega t + phase) goes down to "
                f"{force.minimum:g} N; a push-only contact needs Fd >= 0 throughout "
                "(desired >= |amplitude|)",
                param="amplitude" if scenario.force.amplitude else "mean",
            )
    with blame(scenario, "robot"):
        _check_start_on_surface(scenario, robot, surface, q0, force.maximum)
    return ScenarioTask(robot, surface, force, motion, q0, start, Rd, scenario.robot.tool_axis)


def _named_robot(scenario: Scenario) -> RobotModel:
    """[`scenario_robot`][], its loading errors naming the ``[robot]`` key to blame."""
    r = scenario.robot
    try:
        return scenario_robot(scenario)
    except (RobotLoadError, InvalidFrameError, InvalidJointError) as exc:
        if isinstance(exc, InvalidFrameError):
            key, value = "frame", repr(r.frame)
        elif isinstance(exc, InvalidJointError):
            key, value = "locked_joints", repr(r.locked_joints)
        else:
            key = "name" if r.name is not None else "urdf"
            value = repr(r.name if r.name is not None else r.urdf)
        raise ScenarioError(f"{scenario.where('robot', key)} = {value}: {exc}", param=key) from exc


def scenario_robot(scenario: Scenario) -> RobotModel:
    """The arm a scenario names."""
    r = scenario.robot
    kw: dict[str, Any] = {"locked_joints": r.locked_joints}
    if r.tool_offset is not None:
        kw["tool_offset"] = r.tool_offset
    if r.gravity is not None:
        kw["gravity"] = r.gravity
    if r.name is not None:
        return RobotModel.from_example_robot_data(r.name, r.frame, r.task, **kw)
    urdf = str(r.urdf)  # RobotSection: exactly one of name and urdf
    if urdf in SHIPPED:
        path = robots_dir() / f"{urdf}.urdf"
        kw.setdefault("gravity", PLANAR_GRAVITY)
    else:
        path = (scenario.base_dir / urdf).resolve()
        if not path.is_file():
            raise ConfigurationError(f"URDF file not found: {path}", param="urdf")
    return RobotModel.from_urdf(path, r.frame, r.task, **kw)


#: How far off the surface a given q0 may put the tool [m] (an approach from further away
#: is asked for with [faults] start_offset).
MAX_START_GAP = 0.01


def _check_start_on_surface(
    scenario: Scenario, robot: RobotModel, surface: Surface, q0: np.ndarray, f_max: float
) -> None:
    """Refuse a given ``q0`` whose tool is far off the surface or pressed deep into it."""
    if scenario.robot.q0 is None:
        return
    position = robot.kinematics(q0)[0]
    depth = min(pl.penetration(position) for pl in surface.planes)  # the least pressed plane
    deepest = 10.0 * f_max / min(pl.stiffness for pl in surface.planes) + 1e-3
    if -MAX_START_GAP <= depth <= deepest:
        return
    where = f"{100 * -depth:.3g} cm off" if depth < 0 else f"{1e3 * depth:.3g} mm into"
    raise ConfigurationError(
        f"q0 puts {robot.frame!r} {where} the surface (allowed: from "
        f"{100 * MAX_START_GAP:g} cm off to {1e3 * deepest:.3g} mm in); omit q0 to start on "
        "the surface, or use [faults] start_offset for an approach from free space",
        param="q0",
    )


def _path_start(scenario: Scenario, robot: RobotModel, surface: CurvedSurface) -> np.ndarray:
    """Where the path starts on a curved surface: its coordinates', else ``start``'s point."""
    m = scenario.motion
    if m.type == "surface" and m.coords is not None:
        return surface.chart(np.asarray(m.coords, dtype=float))[0]
    if m.start is not None:
        return surface.project(np.asarray(m.start + [0.0] * (3 - len(m.start)), float))
    return surface.project(robot.kinematics(_start_posture(scenario, robot))[0])


def _start_posture(scenario: Scenario, robot: RobotModel) -> np.ndarray:
    """The posture the start is taken from: ``q0``, else ``ik_seed``, else the reference."""
    r = scenario.robot
    if r.q0 is not None:
        return vector(r.q0, robot.nq, "q0")
    if r.ik_seed is not None:
        return vector(r.ik_seed, robot.nq, "ik_seed")
    return robot.reference_configuration


def _start(
    scenario: Scenario, robot: RobotModel, surface: Surface, nx: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The start configuration, the path's start point and the desired tool rotation."""
    m = scenario.motion
    if isinstance(surface, CurvedSurface):
        start = surface.anchor  # the path's start (scenario_task anchored it there)
    elif m.start is not None:
        start = surface.project(np.asarray(m.start + [0.0] * (3 - len(m.start)), float))
    else:
        start = surface.project(robot.kinematics(_start_posture(scenario, robot))[0])
    axis = mean_normal(surface)  # the tool's axis and approach: the normals' mean
    tool_axis = scenario.robot.tool_axis
    given = scenario.robot.q0
    q0 = None if given is None else vector(given, robot.nq, "q0")
    # the tool's other axes: as close as they can be to theirs at q0, else the reference's
    twist = robot.kinematics(robot.reference_configuration if q0 is None else q0)[1]
    Rd = tool_rotation(axis, tool_axis, twist) if robot.task == "pose" else None
    if q0 is None:
        seed: np.ndarray | list[float] | None = scenario.robot.ik_seed
        offset = scenario.faults.start_offset
        if offset > 0.0:  # off the surface: near the posture that touches it (one branch)
            seed = solve_start(
                robot, start[:nx], Rd, seed_configuration=seed, tool_axis=tool_axis
            ).q
        tool = start - offset * axis  # on the arm's side
        q0 = solve_start(robot, tool[:nx], Rd, seed_configuration=seed, tool_axis=tool_axis).q
    return q0, start, Rd
