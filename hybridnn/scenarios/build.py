"""Scenario files: any arm, any plane, any path, in TOML.

A scenario names the arm (an example-robot-data name or a URDF path), the surface, the
desired force and motion, and the controller. :func:`load_scenario` reads and checks it
(the keys are in :data:`SCHEMA`, see :mod:`hybridnn.scenarios.schema`), :func:`build_scenario`
turns it into a plant, a controller and a start configuration, :func:`run_scenario`
simulates it.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hybridnn._checks import positive, vector
from hybridnn.control.feasibility import check_task
from hybridnn.control.hybrid import HybridController
from hybridnn.control.references import ForceProfiles, Sinusoid
from hybridnn.exceptions import ConfigurationError, ScenarioError
from hybridnn.model.arms import robots_dir
from hybridnn.model.ik import solve_start
from hybridnn.model.robot import RobotModel
from hybridnn.model.rotations import tool_axis_rotation
from hybridnn.model.surface import Surface
from hybridnn.scenarios.controller import (
    build_controller,
    check_scenario_stability,
    scenario_nominal,
)
from hybridnn.scenarios.motions import motion_profile
from hybridnn.scenarios.plants import (
    build_plant,
    check_slip_step,
    scenario_armature,
    scenario_friction,
)
from hybridnn.scenarios.schema import (
    SCHEMA,
    Scenario,
    blame,
    load_scenario,
    parse_override,
    parse_scenario,
    schema_markdown,
    section_kwargs,
)
from hybridnn.scenarios.surfaces import mean_normal, scenario_force, scenario_surface
from hybridnn.simulation.faults import Faults
from hybridnn.simulation.loop import FORCE_BOUND, SafetyLimits, simulate
from hybridnn.simulation.plant import Plant
from hybridnn.simulation.trajectory import Trajectory

__all__ = [
    "SCHEMA",
    "BuiltScenario",
    "Scenario",
    "build_scenario",
    "load_scenario",
    "motion_profile",
    "parse_override",
    "parse_scenario",
    "run_scenario",
    "scenario_nominal",
    "scenario_robot",
    "schema_markdown",
]

# ---------------------------------------------------------------------- building
SHIPPED = {"two_link_planar", "three_link_planar"}


def scenario_robot(scenario: Scenario) -> RobotModel:
    """The arm a scenario names."""
    r = scenario["robot"]
    kw: dict[str, Any] = {"locked_joints": r["locked_joints"]}
    if r["gravity"] is not None:
        kw["gravity"] = r["gravity"]
    if r["name"] is not None:
        return RobotModel.from_example_robot_data(r["name"], r["frame"], r["task"], **kw)
    urdf = r["urdf"]
    if urdf in SHIPPED:
        path = robots_dir() / f"{urdf}.urdf"
        kw.setdefault("gravity", (0.0, -9.8, 0.0))
    else:
        path = (scenario.base_dir / urdf).resolve()
    return RobotModel.from_urdf(path, r["frame"], r["task"], **kw)


@dataclass
class BuiltScenario:
    """What :func:`build_scenario` makes: the plant, the controller, the start."""

    plant: Plant
    controller: HybridController
    q0: np.ndarray
    scenario: Scenario
    limits: SafetyLimits


def build_scenario(scenario: Scenario, duration: float | None = None) -> BuiltScenario:
    """The plant, the controller and the start configuration of a scenario.

    Every value is checked by the constructor it feeds; an error names the file (or the
    ``--set`` option), the section and the key. The task is checked along its whole path
    over ``duration`` (default: the scenario's) before anything is simulated
    (:func:`hybridnn.control.feasibility.check_task`).

    Raises:
        ScenarioError: for a value a constructor refuses, an arm that does not load, an
            unreachable start, or a task the arm cannot do along its path.
    """
    s = scenario.sections
    with blame(scenario, "", "simulation"):
        positive(scenario.duration, "duration")
        positive(s["simulation"]["dt"], "dt")
        limits = SafetyLimits(**section_kwargs(scenario, "simulation", exclude=_LOOP_KEYS))
    with blame(scenario, "robot"):
        robot = scenario_robot(scenario)
    effort_limits = urdf_effort_limits(robot)
    if effort_limits is not None:  # a run that commands more is never "ok"
        limits = dataclasses.replace(limits, effort=tuple(effort_limits.tolist()))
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
    with blame(scenario, "faults"):
        positive(s["faults"]["start_offset"], "start_offset", allow_zero=True)
        faults = Faults(**section_kwargs(scenario, "faults", exclude=("start_offset",)))
    with blame(scenario, "robot", "motion", "faults"):
        q0, start, Rd = _start(scenario, robot, surface, nx)
    with blame(scenario, "motion"):
        motion = motion_profile(s["motion"], start, surface, nx)
    force = scenario_force(scenario, surface.p)
    with blame(scenario, "force"):
        if force.minimum < 0.0:  # a push-only contact cannot pull
            raise ConfigurationError(
                f"Fd = desired + amplitude sin(omega t + phase) goes down to "
                f"{force.minimum:g} N; a push-only contact needs Fd >= 0 throughout "
                "(desired >= |amplitude|)",
                param="amplitude" if scenario["force"]["amplitude"] else "mean",
            )
    with blame(scenario, "simulation"):
        bound = force_bound(s["simulation"]["max_force"], force, surface.p)
    limits = dataclasses.replace(limits, max_force=bound, joint_names=tuple(robot.joint_names))
    with blame(scenario, "robot"):
        _check_start_on_surface(scenario, robot, surface, q0, force.maximum)
    friction = scenario_friction(scenario, robot, surface, q0, force.maximum)
    armature = scenario_armature(scenario, robot)
    ctrl = build_controller(
        scenario, robot, surface, force, motion, q0, Rd, effort_limits, friction, armature
    )
    with blame(scenario, "surface", "motion", "robot"):
        check_task(
            robot,
            surface,
            force,
            motion,
            q0,
            scenario.duration if duration is None else duration,
            orientation=Rd,
            effort=_task_effort(effort_limits, ctrl.torque_limit),
            damping=ctrl.damping,
        )
    check_scenario_stability(scenario, ctrl, robot, surface, q0)
    check_slip_step(scenario, robot, surface, q0, friction, force.maximum)
    plant = build_plant(scenario, robot, surface, faults, friction, armature)
    return BuiltScenario(plant, ctrl, q0, scenario, limits)


#: How far off the surface a given q0 may put the tool [m] (an approach from further away
#: is asked for with [faults] start_offset).
MAX_START_GAP = 0.01


def _check_start_on_surface(
    scenario: Scenario, robot: RobotModel, surface: Surface, q0: np.ndarray, f_max: float
) -> None:
    """Refuse a given ``q0`` whose tool is far off the surface or pressed deep into it."""
    if scenario["robot"]["q0"] is None:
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


def _task_effort(effort: np.ndarray | None, torque_limit: np.ndarray | None) -> np.ndarray | None:
    """What a joint may give: the smaller of its effort limit and the controller's limit."""
    if effort is None or torque_limit is None:
        return torque_limit if effort is None else effort
    return np.minimum(effort, torque_limit)


def urdf_effort_limits(robot: RobotModel) -> np.ndarray | None:
    """The URDF's effort limits [N m] (``inf`` where a joint has none); None if none has."""
    effort = np.asarray(robot.effort_limits, dtype=float).copy()
    effort[~np.isfinite(effort) | (effort <= 0)] = np.inf
    return effort if np.any(np.isfinite(effort)) else None


#: [simulation] keys that are not safety limits (or not as the file gives them).
_LOOP_KEYS = ("dt", "mode", "control_period", "plant", "max_force")


def force_bound(
    value: float | list[float] | str, force: Sinusoid | ForceProfiles, p: int
) -> tuple[float, ...] | None:
    """``[simulation] max_force`` per force direction [N] (None for ``"none"``).

    Raises:
        ConfigurationError: for a word other than "derived" or "none", a bound that is not
            positive, or a list of the wrong length.
    """
    if value == "none":
        return None
    if value == "derived":
        peaks = (
            [f.maximum for f in force.profiles]
            if isinstance(force, ForceProfiles)
            else [force.maximum]
        )
        return tuple(FORCE_BOUND * float(f) for f in peaks)
    if isinstance(value, str):
        raise ConfigurationError(
            f'max_force must be a number, one per plane, "derived" or "none", got {value!r}',
            param="max_force",
        )
    values = [float(value)] * p if np.isscalar(value) else [float(v) for v in value]
    if len(values) != p:
        raise ConfigurationError(
            f"max_force needs one value per plane ({p}), got {len(values)}", param="max_force"
        )
    return tuple(positive(v, "max_force") for v in values)


def _start(
    scenario: Scenario, robot: RobotModel, surface: Surface, nx: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The start configuration, the path's start point and the desired tool rotation."""
    s = scenario.sections
    m = s["motion"]
    ref_pos, ref_rot, _ = robot.kinematics(robot.reference_configuration)
    if m["start"] is not None:
        start = surface.project(np.asarray(m["start"] + [0.0] * (3 - len(m["start"])), float))
    else:
        start = surface.project(ref_pos)
    axis = mean_normal(surface)  # the tool's axis and approach: the normals' mean
    Rd = tool_axis_rotation(axis, ref_rot[:, 0]) if robot.task == "pose" else None
    if s["robot"]["q0"] is not None:
        q0 = vector(s["robot"]["q0"], robot.nq, "q0")
        if Rd is not None:
            Rd = tool_axis_rotation(axis, robot.kinematics(q0)[1][:, 0])
    else:
        seed = s["robot"]["ik_seed"]
        tool = start - s["faults"]["start_offset"] * axis  # on the arm's side
        q0 = solve_start(robot, tool if nx == 3 else tool[:2], Rd, seed_configuration=seed).q
    return q0, start, Rd


def check_duration(scenario: Scenario, duration: float | None, option: str) -> float:
    """The run's duration (``duration`` overriding the file's), checked against the steps.

    Raises:
        ScenarioError: for a duration shorter than one control period.
    """
    sim = scenario["simulation"]
    run = scenario.duration if duration is None else float(duration)
    where = f"{option} {run:g}" if duration is not None else scenario.where("", "duration")
    period = max(sim["dt"], sim["control_period"] or 0.0)
    if not run >= period:
        raise ScenarioError(
            f"{where}: shorter than one control period ({period:g} s)", param="duration"
        )
    return run


def settle_window(scenario: Scenario, duration: float) -> float:
    """When a run's RMS and max errors start: ``settle``, or a third of a shorter run.

    The window used is recorded with the run (``window_start`` in ``metrics.json``), and
    a shortened one is warned of (once per process).
    """
    settle = float(scenario[""]["settle"])
    if settle < duration:
        return settle
    warnings.warn(
        f"settle = {settle:g} s is not shorter than the run ({duration:g} s): errors are "
        "taken after a third of the run",
        stacklevel=2,
    )
    return duration / 3


def run_scenario(
    scenario: Scenario | str | Path,
    *,
    duration: float | None = None,
    progress: bool = False,
    callback: Any = None,
    built: BuiltScenario | None = None,
) -> Trajectory:
    """Build and simulate a scenario (a loaded one, or a file's path).

    Args:
        scenario: A :class:`Scenario` or the path of a scenario file.
        duration: Overrides the scenario's duration [s].
        progress: Show a progress bar.
        callback: Called after every control step (see :func:`simulate`).
        built: The scenario already built (:func:`build_scenario`).

    Raises:
        ScenarioError: for a bad scenario, or a duration shorter than one control period.
    """
    if isinstance(scenario, str | Path):
        scenario = load_scenario(scenario)
    elif not isinstance(scenario, Scenario):
        raise ScenarioError(
            f"run_scenario takes a Scenario (load_scenario) or a path, got "
            f"{type(scenario).__name__}"
        )
    run = check_duration(scenario, duration, "duration")
    b = built or build_scenario(scenario, run)
    sim = scenario["simulation"]
    ran = scenario.to_dict()
    ran["duration"] = run  # what actually ran
    meta = {
        "case": scenario[""]["name"] or (scenario.path.stem if scenario.path else "scenario"),
        "scenario": ran,
        "overrides": list(scenario.overrides.values()),
        "window_start": settle_window(scenario, run),
        "title": scenario[""]["name"] or (scenario.path.stem if scenario.path else ""),
    }
    if b.controller.orientation is not None:
        meta["orientation"] = b.controller.orientation.tolist()
    return simulate(
        b.plant,
        b.controller,
        run,
        b.q0,
        dt=sim["dt"],
        control_period=sim["control_period"],
        mode=sim["mode"],
        progress=progress,
        callback=callback,
        meta=meta,
        limits=b.limits,
    )
