"""Scenario files: any arm, any plane, any path, in TOML.

A scenario names the arm (an example-robot-data name or a URDF path), the surface, the
desired force and motion, and the controller. [`load_scenario`][] reads and checks it
(the keys are in [`SCHEMA`][], see [`hybridnn.scenarios.schema`][hybridnn.scenarios.schema]),
[`build_scenario`][] turns it into a plant, a controller and a start configuration,
[`run_scenario`][] simulates it.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hybridnn._checks import positive
from hybridnn.control.feasibility import check_task
from hybridnn.control.hybrid import HybridController
from hybridnn.control.interface import Controller
from hybridnn.control.normal_estimate import EstimatedNormal
from hybridnn.control.references import ForceProfiles, Sinusoid
from hybridnn.control.surface_path import NormalOrientation
from hybridnn.exceptions import ConfigurationError, ScenarioError
from hybridnn.model.curved import CurvedSurface
from hybridnn.model.robot import RobotModel
from hybridnn.model.workpiece import Workpiece
from hybridnn.scenarios.controller import (
    build_controller,
    check_scenario_stability,
    scenario_nominal,
)
from hybridnn.scenarios.motions import motion_profile
from hybridnn.scenarios.plants import scenario_armature, scenario_friction
from hybridnn.scenarios.registry import CONTROLLERS, PLANTS, ControllerContext, PlantContext
from hybridnn.scenarios.scenario import Scenario, blame
from hybridnn.scenarios.schema import (
    SCHEMA,
    load_scenario,
    parse_override,
    parse_scenario,
    schema_markdown,
)
from hybridnn.scenarios.task import ScenarioTask, scenario_robot, scenario_task
from hybridnn.scenarios.workpiece import scenario_workpiece
from hybridnn.simulation.faults import ControlLink
from hybridnn.simulation.limits import derived_max_force
from hybridnn.simulation.loop import SafetyLimits, control_steps, simulate
from hybridnn.simulation.plant import ArmPlant, Plant
from hybridnn.simulation.trajectory import Trajectory

_log = logging.getLogger(__name__)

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
    "ScenarioTask",
    "scenario_robot",
    "scenario_task",
    "schema_markdown",
]

# ---------------------------------------------------------------------- building


@dataclass
class BuiltScenario:
    """What [`build_scenario`][] makes: the plant, the controller, the start.

    ``controller`` is the one ``[controller] type`` names; ``hybrid`` is the scenario's
    hybrid controller, the same object for ``type = "hybridnn"`` (the checks before a run
    are made with its limits).
    """

    plant: Plant
    controller: Controller
    q0: np.ndarray
    scenario: Scenario
    limits: SafetyLimits
    hybrid: HybridController
    link: ControlLink | None = None
    workpiece: Workpiece | None = None


def build_scenario(scenario: Scenario, duration: float | None = None) -> BuiltScenario:
    """The plant, the controller and the start configuration of a scenario.

    Every value is checked by the constructor it feeds; an error names the file (or the
    ``--set`` option), the section and the key. The task is checked along its whole path
    over ``duration`` (default: the scenario's) before anything is simulated
    ([`hybridnn.control.feasibility.check_task`][hybridnn.control.feasibility.check_task]).

    Raises:
        ScenarioError: for a value a constructor refuses, an arm that does not load, an
            unreachable start, or a task the arm cannot do along its path.
    """
    limits = scenario.simulation.safety_limits()
    task = scenario_task(scenario)
    robot, surface, force, motion, q0 = task.robot, task.surface, task.force, task.motion, task.q0
    Rd: Any = task.orientation
    if scenario.sensor.wrist and scenario.sensor.tool_mass > 0.0:
        with blame(scenario, "sensor"):  # the tool is part of the arm, as the user declared
            robot = robot.copy(payload=scenario.sensor.mount(robot).payload())
    if isinstance(surface, CurvedSurface) and task.orientation is not None:
        with blame(scenario, "motion", "robot"):  # the tool follows the normal
            Rd = NormalOrientation(surface, motion, task.orientation)
    effort_limits = urdf_effort_limits(robot)
    if effort_limits is not None:  # a run that commands more is never "ok"
        limits = dataclasses.replace(limits, effort=tuple(effort_limits.tolist()))
    faults = scenario.faults.faults()
    with blame(scenario, "simulation"):
        bound = force_bound(scenario.simulation.max_force, force, surface.p)
    limits = dataclasses.replace(limits, max_force=bound, joint_names=tuple(robot.joint_names))
    friction = scenario_friction(scenario, robot, surface, q0, force.maximum)
    armature = scenario_armature(scenario, robot)
    hybrid = build_controller(
        scenario, robot, surface, force, motion, q0, Rd, effort_limits, friction, armature
    )
    with blame(scenario, "surface", "motion", "robot", "controller"):
        checked = check_task(  # the surface as the controller knows it (the plane it is told)
            robot,
            hybrid.surface if isinstance(hybrid.surface, EstimatedNormal) else surface,
            force,
            motion,
            q0,
            scenario.duration if duration is None else duration,
            orientation=Rd,
            effort=_task_effort(effort_limits, hybrid.torque_limit),
            damping=hybrid.damping,
            tool_axis=task.tool_axis,
        )
    workpiece, clearance = scenario_workpiece(  # the links against the solid, along the path
        scenario, robot, surface, motion, checked, hybrid.period
    )
    limits = dataclasses.replace(limits, workpiece=clearance)
    kind = scenario.controller.type
    if kind == "hybridnn":
        check_scenario_stability(scenario, hybrid, robot, surface, q0)
    # The baselines' gravity model: the arm for "known", else the scenario's nominal (not
    # built for the paper's controller, which has its own).
    if kind == "hybridnn" or scenario.controller.compensator == "known":
        nominal = hybrid.robot
    else:
        nominal = scenario_nominal(scenario, hybrid.robot)
    context = ControllerContext(
        scenario,
        hybrid.robot,
        hybrid.surface,
        force,
        motion,
        q0,
        Rd,
        nominal,
        hybrid.period,
        hybrid,
    )
    with blame(scenario, "controller"):
        ctrl = CONTROLLERS.builder(kind)(context)
    ctrl.guard = scenario.faults.guard()  # the controller knows its sensor's range
    plant_context = PlantContext(
        scenario, robot, surface, faults, friction, armature, q0, force.maximum
    )
    with blame(scenario, "simulation"):
        plant = PLANTS.builder(scenario.simulation.plant)(plant_context)
    if scenario.sensor.wrist and isinstance(plant, ArmPlant):  # the library's plants (schema)
        with blame(scenario, "sensor"):
            plant.wrist = scenario.sensor.channel(  # the force along the local normal
                robot, surface, hybrid.period, faults.bad_sample_rate, faults.seed
            )
    link = scenario.faults.link()
    return BuiltScenario(plant, ctrl, q0, scenario, limits, hybrid, link, workpiece)


def _task_effort(effort: np.ndarray | None, torque_limit: np.ndarray | None) -> np.ndarray | None:
    """What a joint may give: the smaller of its effort limit and the controller's limit."""
    if effort is None or torque_limit is None:
        return torque_limit if effort is None else effort
    return np.minimum(effort, torque_limit)


def urdf_effort_limits(robot: RobotModel) -> np.ndarray | None:
    """The URDF's effort limits [N m] (``inf`` where a joint has none); None if none has."""
    return robot.effort_bounds()


def force_bound(
    value: float | list[float] | str, force: Sinusoid | ForceProfiles, p: int
) -> tuple[float, ...] | None:
    """``[simulation] max_force`` per force direction [N] (None for ``"none"``).

    Raises:
        ConfigurationError: for a list of the wrong length (the words and the signs are
            checked by [`SimulationSection`][hybridnn.scenarios.config.SimulationSection]).
    """
    if value == "none":
        return None
    if value == "derived" or isinstance(value, str):
        return derived_max_force(force)
    given = np.atleast_1d(np.asarray(value, dtype=float))
    values = [float(v) for v in (np.repeat(given, p) if np.ndim(value) == 0 else given)]
    if len(values) != p:
        raise ConfigurationError(
            f"max_force needs one value per plane ({p}), got {len(values)}", param="max_force"
        )
    return tuple(values)


def check_duration(scenario: Scenario, duration: float | None, option: str) -> float:
    """The run's duration (``duration`` overriding the file's), checked against the steps.

    Raises:
        ScenarioError: for a duration shorter than one control period.
    """
    run = scenario.duration if duration is None else float(duration)
    where = f"{option} {run:g}" if duration is not None else scenario.where("", "duration")
    period = scenario.simulation.period
    try:
        control_steps(positive(run, "duration"), period)
    except ConfigurationError as exc:
        raise ScenarioError(
            f"{where}: shorter than one control period ({period:g} s)", param="duration"
        ) from exc
    return run


def settle_window(scenario: Scenario, duration: float) -> float:
    """When a run's RMS and max errors start: ``settle``, or a third of a shorter run.

    The window used is recorded with the run (``window_start`` in ``metrics.json``); a
    shortened one is logged (an expected outcome of ``--duration``, not a warning).
    """
    settle = scenario.top.settle
    if settle < duration:
        return settle
    _log.info(
        "settle = %g s is not shorter than the run (%g s): errors are taken after a third "
        "of the run",
        settle,
        duration,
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
        scenario: A [`Scenario`][] or the path of a scenario file.
        duration: Overrides the scenario's duration [s].
        progress: Show a progress bar.
        callback: Called after every control step (see [`simulate`][]).
        built: The scenario already built ([`build_scenario`][]).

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
    sim = scenario.simulation
    ran = scenario.to_dict()
    ran["duration"] = run  # what actually ran
    meta = {
        "case": scenario.name,
        "scenario": ran,
        "overrides": list(scenario.overrides.values()),
        "window_start": settle_window(scenario, run),
        "title": scenario.top.name or (scenario.path.stem if scenario.path else ""),
    }
    if b.hybrid.orientation is not None:
        meta["orientation"] = b.hybrid.orientation.tolist()
    if b.workpiece is not None:  # the solid the links are checked against (the viewer's)
        check = b.limits.workpiece
        meta["workpiece"] = b.workpiece.to_dict() if check is None else check.describe()
    return simulate(
        b.plant,
        b.controller,
        run,
        b.q0,
        dt=sim.dt,
        control_period=sim.control_period,
        mode=sim.mode,
        progress=progress,
        callback=callback,
        meta=meta,
        limits=b.limits,
        link=b.link,
    )
