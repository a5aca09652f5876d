"""A scenario's workpiece: the solid its ``[surface]`` keys give, checked against the arm.

[`scenario_workpiece`][] builds the solid
([`workpiece_of`][hybridnn.model.workpiece.workpiece_of]: a table's ``size``,
``thickness`` and ``center``, a pipe's ``length``, a height map's ``thickness``), refuses a
desired path that leaves a table's top face or a pipe's length, and checks the arm's links
against it at the configurations the task check found along the path
([`LinkClearance.check_path`][hybridnn.simulation.collisions.LinkClearance.check_path]);
the check it returns goes into the run's safety limits, so that the run is checked too.
"""

from __future__ import annotations

import logging

import numpy as np

from hybridnn.control.feasibility import TaskCheck
from hybridnn.control.references import Profile
from hybridnn.exceptions import ConfigurationError, RobotLoadError, ScenarioError
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import Surface
from hybridnn.model.workpiece import Workpiece, path_off_workpiece, workpiece_of
from hybridnn.scenarios.scenario import Scenario, blame
from hybridnn.simulation.collisions import LinkClearance

log = logging.getLogger(__name__)

#: The surface types whose ``center`` is a table's (a sphere's is its own centre).
_TABLES = ("plane", "planes")


def _path(motion: Profile, times: np.ndarray) -> np.ndarray:
    """The desired path's points at ``times`` ``(N, 3)`` [m] (a planar one at z = 0)."""
    pts = np.array([np.asarray(motion(float(t)).value, dtype=float) for t in times])
    return np.c_[pts, np.zeros((len(pts), 3 - pts.shape[1]))] if pts.shape[1] < 3 else pts


def scenario_workpiece(
    scenario: Scenario,
    robot: RobotModel,
    surface: Surface,
    motion: Profile,
    checked: TaskCheck,
    period: float,
) -> tuple[Workpiece, LinkClearance | None]:
    """The scenario's workpiece and its links' check (None for ``clearance = "none"``).

    Args:
        scenario: The scenario (its ``[surface]`` keys).
        robot: The arm.
        surface: The surface as the plant has it.
        motion: The desired path.
        checked: The task check's samples along the path (their configurations).
        period: The control period [s] (the run's check rate).

    Raises:
        ScenarioError: for a path that leaves a table or pipe, an arm whose collision
            geometry does not load, or a link inside the workpiece along the path (naming
            the link, the time and its clearance).
    """
    s = scenario.surface
    path = _path(motion, checked.t)
    with blame(scenario, "surface"):
        center = s.center if s.type in _TABLES else None
        workpiece = workpiece_of(
            surface, size=s.size, thickness=s.thickness, length=s.length, center=center, path=path
        )
        off = path_off_workpiece(workpiece, checked.t, path)
        if off is not None:
            t, beyond, solid = off
            key = "length" if solid.kind == "cylinder" else "size"
            raise ConfigurationError(
                f"the desired path leaves {solid.describe()} at t = {t:.3f} s, "
                f"{100 * beyond:.3g} cm beyond its edge: make it larger or move it ([surface] "
                f"{key}{', center' if key == 'size' else ', point'})",
                param=key,
            )
    if s.clearance == "none":
        return workpiece, None
    try:
        check = LinkClearance(robot, workpiece, clearance=float(s.clearance), period=period)
    except RobotLoadError as exc:
        raise ScenarioError(
            f'{scenario.where("surface", "clearance")}: {exc}; set it to "none" to run '
            "without checking the links",
            param="clearance",
        ) from exc
    with blame(scenario, "surface", "motion", "robot"):
        found = check.check_path(checked.t, checked.q)
    if found.nearest is not None:
        log.info(
            "least clearance along the path: %.3g cm (%s, %s) at t = %.3f s",
            100 * found.nearest.distance,
            found.nearest.link,
            found.nearest.solid,
            found.at,
        )
    return workpiece, check
