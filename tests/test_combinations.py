"""The combination matrix: a slice of its cells, each ok and within every mark or refused by name.

The slice has every surface, sensor, plant, arm and path of the matrix at least once
(``hybridnn.studies.combinations``); the marks are checked on the plant's own force. A
trajectory whose true force peaks at 1.3 Fd while its sensor reads Fd is caught as a miss.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hybridnn.scenarios.build import build_scenario, parse_scenario, run_scenario
from hybridnn.simulation.collisions import LinkClearance
from hybridnn.studies.combinations import (
    ARMS,
    FORCE,
    FORCE_RMS,
    PATHS,
    PEAK,
    PLANTS,
    SENSORS,
    SURFACES,
    Cell,
    cell_marks,
    cell_scenario,
    cells,
    run_cell,
    table_markdown,
    verdict,
)

#: Each cell of the slice and what it must give: "ok" (said ok, every mark met) or the
#: words of its refusal.
SLICE = {
    Cell("panda", "plane", "force", "pinocchio", "hold"): "ok",
    Cell("panda", "planes", "wrench", "mujoco", "path"): "ok",
    Cell("kinova", "sphere", "wrist", "pinocchio", "hold"): "ok",
    Cell("panda", "cylinder", "wrist", "mujoco", "hold"): "ok",
    Cell("ur5", "heightmap", "force", "pinocchio", "path"): "ok",
    Cell("ur5", "sphere", "wrist", "mujoco", "path"): "ok",
    Cell("kinova", "planes", "force", "pinocchio", "path"): "ok",
    # MuJoCo's height field does not give the surface's stiffness (its start check)
    Cell("panda", "heightmap", "wrench", "mujoco", "hold"): "does not give its stiffness",
    # the tool touches beside its modelled contact: the ur5's flange 45 deg into the
    # corner, in the fence
    Cell("ur5", "planes", "wrench", "mujoco", "path"): "'wrist_3_link' is 22.1 mm deeper",
    Cell("kinova", "plane", "wrist", "mujoco", "path"): "ok",  # pressing with its tip
}
#: The slice's simulated time [s] (the RMS from the default settle, 1 s).
DURATION = 1.5


def test_the_slice_covers_every_value_of_every_axis() -> None:
    """Each surface, sensor, plant, arm and path is in the slice; the matrix has 180 cells."""
    axes = {"surface": SURFACES, "sensor": SENSORS, "plant": PLANTS, "arm": ARMS, "path": PATHS}
    for name, values in axes.items():
        assert {getattr(c, name) for c in SLICE} == set(values), name
    every = cells()
    assert len(every) == len(set(every)) == 5 * 3 * 2 * 3 * 2
    assert set(SLICE) <= set(every)


def test_a_cell_is_built_only_from_the_allowed_sections() -> None:
    """Robot, surface, force, motion, the sensor's keys and the plant: no controller key."""
    for cell in cells():
        data = cell_scenario(cell)
        allowed = {"name", "duration", "robot", "surface", "force", "motion", "simulation"}
        assert set(data) <= allowed | {"sensor", "faults"}, cell.label
        assert set(data["simulation"]) == {"plant"}
        assert set(data.get("faults", {})) <= {"wrench_sensor"}


@pytest.mark.parametrize(
    "cell",
    list(SLICE),
    ids=lambda c: c.label.replace(" ", "-"),
)
def test_a_cell_is_ok_within_every_mark_or_refused_by_name(cell: Cell) -> None:
    """Ok with force RMS <= 1 % Fd, peak <= 1.2 Fd, joints, efforts and links within; or refused."""
    row = run_cell(cell, DURATION)
    expected = SLICE.get(cell, "ok")
    if expected != "ok":
        assert row["status"] == "refused" and row["stage"] == "build", row
        assert expected in row["reason"]
        return
    assert row["status"] == "ok", (row["status"], row.get("reason"), row.get("missed"))
    assert row["run_status"] == "ok" and row["missed"] == []
    assert row["force_rms"] <= FORCE_RMS
    assert row["peak"] <= PEAK
    assert row["effort"] is not None and row["effort"] <= 1.0
    assert row["joint_excess"] is not None and row["joint_excess"] <= 0.0
    assert row["clearance"] is not None and row["clearance"] >= 0.0
    assert row["tool_depth"] == 0.0
    assert row["simulated"] == pytest.approx(DURATION, abs=2e-3)
    assert row["loop"] in ("python", "compiled")
    line = table_markdown([row]).splitlines()[-1]
    assert line.startswith(f"| {cell.arm} | {cell.surface} |") and "| ok |" in line


@pytest.fixture(scope="module")
def held() -> tuple:
    """A short run of the panda holding 10 N on its table, its arm and its links' check."""
    cell = Cell("panda", "plane", "force", "pinocchio", "hold")
    scenario = parse_scenario(cell_scenario(cell, 0.6), cell.label)
    built = build_scenario(scenario)
    traj = run_scenario(scenario, built=built)
    robot = built.plant.robot
    assert built.workpiece is not None
    # the record's force is the plant's own: the table's spring at the recorded tool point
    spring = np.array([built.plant.surface.forces(x) for x in traj.position])
    np.testing.assert_allclose(traj.force, spring, atol=1e-9)
    return traj, robot, LinkClearance(robot, built.workpiece)


def test_the_marks_read_the_plants_force_not_the_sensors(held: tuple) -> None:
    """True force peaking at 1.3 Fd while the sensor reads Fd: a miss; the reverse: ok."""
    traj, robot, check = held
    assert verdict("ok", cell_marks(traj, robot, check, 0.4)) == "ok"
    bump = np.exp(-(((traj.t - 0.5) / 0.01) ** 2))[:, None]  # a 10 ms pulse at 0.5 s
    pressed = dataclasses.replace(
        traj,
        force=traj.force_desired * (1.0 + 0.3 * bump),
        force_measured=traj.force_desired.copy(),
    )
    marks = cell_marks(pressed, robot, check, 0.4)
    assert marks.peak == pytest.approx(1.3, abs=1e-3)
    assert verdict("ok", marks) == "miss"
    assert any(m.startswith("peak force 1.3 Fd > 1.2 Fd") for m in marks.missed())
    assert marks.measured_gap == pytest.approx(0.3 * FORCE, rel=1e-2)
    told = dataclasses.replace(
        traj, force_measured=traj.force_desired * (1.0 + 0.3 * bump)
    )  # the sensor's reading peaks, the plant's force does not
    assert verdict("ok", cell_marks(told, robot, check, 0.4)) == "ok"


def test_a_joint_beyond_its_range_and_a_link_inside_are_misses(held: tuple) -> None:
    """One sample with joint 4 past its end, or the arm lowered into its table: each a miss."""
    traj, robot, check = held
    q = traj.q.copy()
    j = robot.joints["panda_joint4"]
    q[len(q) // 2, j.q] = j.upper + 0.01
    marks = cell_marks(dataclasses.replace(traj, q=q), robot, check, 0.4)
    assert marks.joint == "panda_joint4" and marks.joint_excess == pytest.approx(0.01)
    assert verdict("ok", marks) == "miss"
    q = traj.q.copy()
    q[-1, robot.joints["panda_joint2"].q] += 0.5  # the shoulder leans forward into the table
    marks = cell_marks(dataclasses.replace(traj, q=q), robot, check, 0.4)
    assert marks.clearance is not None and marks.clearance < 0.0
    assert marks.clearance_time == pytest.approx(traj.t[-1])
    assert verdict("ok", marks) == "miss" and "inside the workpiece" in marks.missed()[-1]
    assert verdict("failed", marks) == "failed"  # a run that said so is no false ok


def test_a_pose_task_holds_still_on_a_curved_surface() -> None:
    """A hold on a sphere keeps the start's rotation (a Hold's point is no function of time)."""
    from hybridnn.control.references import Hold
    from hybridnn.control.surface_path import NormalOrientation
    from hybridnn.model.curved import Sphere

    ball = Sphere([0.5, 0.0, 0.2], 0.15, 1e4)
    point = np.array([0.5, 0.0, 0.35])
    R0 = np.diag([1.0, -1.0, -1.0])  # the tool's z down, on the normal at the ball's top
    held = NormalOrientation(ball, Hold(point), R0)
    np.testing.assert_allclose(held.n0, ball.normal_at(point), atol=1e-12)
    R, omega, alpha = held(0.7)
    np.testing.assert_allclose(R, R0, atol=1e-12)
    assert np.abs(omega).max() < 1e-9 and np.abs(alpha).max() < 1e-6


def test_a_tool_link_deeper_than_the_tool_point_beside_its_tip_is_through_the_workpiece() -> None:
    """The kinova's fingertips on a table: 2.44 mm deeper than its frame, 10.4 cm across.

    Pressing with the frame, the library's check refuses the task before it runs, naming the
    fingertip; the cell presses with the tool's tip (its ``tool_offset``, 2.44 mm on along
    x) and builds. The panda's rubber pads, 9.5 mm past its tool frame but within 2 cm
    across its axis, are its tip: no excess, no offset, and it builds.
    """
    from hybridnn.exceptions import ScenarioError

    cell = Cell("kinova", "plane", "force", "pinocchio", "hold")
    data = cell_scenario(cell, 0.1)
    assert data["robot"]["tool_offset"] == pytest.approx([2.44e-3, 0.0, 0.0], abs=2e-5)
    built = build_scenario(parse_scenario(data, cell.label))
    assert built.limits.workpiece is not None
    assert built.limits.workpiece.contact.deepest(built.q0) is None
    del data["robot"]["tool_offset"]
    scenario = parse_scenario(data, cell.label)
    with pytest.raises(ScenarioError, match=r"'j2s6s200_link_finger_tip_\d' is 2\.4\d mm deeper"):
        build_scenario(scenario)
    panda = Cell("panda", "plane", "force", "pinocchio", "hold")
    data = cell_scenario(panda, 0.1)
    assert "tool_offset" not in data["robot"]
    built = build_scenario(parse_scenario(data, panda.label))
    check = built.limits.workpiece
    assert check is not None and check.tool == ["panda_leftfinger", "panda_rightfinger"]
    assert check.contact.deepest(built.q0) is None
    # the check itself, on the kinova: its fingertip beside the tip, how deep, how far across
    deep = _kinova_fingertips()
    assert deep.excess == pytest.approx(2.44e-3, abs=2e-5)
    assert deep.across == pytest.approx(0.104, abs=2e-3)


def _kinova_fingertips():  # type: ignore[no-untyped-def]
    """The kinova's tool check at its start on the table cell (built with the check off)."""
    cell = Cell("kinova", "plane", "force", "pinocchio", "hold")
    data = cell_scenario(cell, 0.1)
    data["surface"] = {**data["surface"], "clearance": "none"}
    del data["robot"]["tool_offset"]  # pressing with the frame
    built = build_scenario(parse_scenario(data, cell.label))
    assert built.workpiece is not None
    from hybridnn.simulation.collisions import LinkClearance

    robot = built.hybrid.robot
    check = LinkClearance(robot, built.workpiece)
    deep = check.contact.deepest(built.q0)
    assert deep is not None and deep.link.startswith("j2s6s200_link_finger_tip_")
    return deep
