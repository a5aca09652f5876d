"""The workpiece as a solid: its extent per surface, the links' clearance, the checks."""

from __future__ import annotations

from pathlib import Path

import coal
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import pytest

from hybridnn.exceptions import ConfigurationError, ScenarioError
from hybridnn.model.curved import Cylinder, Sphere
from hybridnn.model.heightmap import HeightMap
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import Planes, PlaneSurface
from hybridnn.model.workpiece import THICKNESS, Workpiece, workpiece_of
from hybridnn.reports.scene import RunScene
from hybridnn.scenarios.build import build_scenario, load_scenario, run_scenario
from hybridnn.simulation.collisions import LinkClearance, WorkpieceCollisionError

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

#: A three-joint arm of boxes: a 30 cm column (yaw), a 40 cm upper arm (shoulder pitch at
#: z = 0.3 m), a 40 cm forearm (elbow pitch) ending 1 cm before the tool point.
ARM = """<?xml version="1.0"?>
<robot name="boxes">
  <link name="base"/>
  <link name="column">
    <inertial><origin xyz="0 0 0.15"/><mass value="2.0"/>
      <inertia ixx="0.02" iyy="0.02" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.15"/><geometry><box size="0.06 0.06 0.3"/></geometry></collision>
  </link>
  <link name="upper_arm">
    <inertial><origin xyz="0.2 0 0"/><mass value="1.5"/>
      <inertia ixx="0.001" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.04 0.04"/></geometry></collision>
  </link>
  <link name="forearm">
    <inertial><origin xyz="0.2 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" iyy="0.015" izz="0.015" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.195 0 0"/><geometry><box size="0.39 0.04 0.04"/></geometry></collision>
  </link>
  <link name="tool"/>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="column"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="100" velocity="3"/></joint>
  <joint name="shoulder" type="revolute"><parent link="column"/><child link="upper_arm"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="100" velocity="3"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="2.8" effort="100" velocity="3"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="forearm"/><child link="tool"/>
    <origin xyz="0.4 0 0"/></joint>
</robot>
"""

#: The arm pressing 10 N down on a 70 x 40 cm table 8 cm above its shoulder with a 5 cm
#: probe (the bare forearm's lower edge, 42 deg below level, would be 8 mm deeper in the
#: table than its tool point), sliding away from its base: its upper arm comes down to
#: the table's near edge as it reaches out.
TABLE = """
name = "boxes_table"
duration = 2.6
[robot]
urdf = "boxes.urdf"
frame = "tool"
task = "position"
tool_offset = [0.05, 0.0, 0.0]
ik_seed = [0.0, -0.9, 1.8]
[surface]
point = [0.5, 0.0, 0.38]
normal = [0.0, 0.0, -1.0]
center = [0.46, 0.0, 0.38]
size = [0.7, 0.4]
stiffness = 1e4
[force]
desired = 10.0
[motion]
type = "line"
start = [0.5, 0.0, 0.38]
direction = [1.0, 0.0, 0.0]
speed = 0.1
[controller]
compensator = "known"
"""


@pytest.fixture(scope="module")
def boxes(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The box arm's URDF and its table scenario, in a folder of their own."""
    folder = tmp_path_factory.mktemp("boxes")
    (folder / "boxes.urdf").write_text(ARM)
    (folder / "table.toml").write_text(TABLE)
    return folder


def _arm(boxes: Path) -> RobotModel:
    return RobotModel.from_urdf(boxes / "boxes.urdf", "tool", "position")


def test_table_is_a_box_behind_the_plane_centred_under_the_path() -> None:
    """A plane's table: its size and thickness behind the surface, centred under the path."""
    plane = PlaneSurface([0.0, 0.0, 0.45], [0.0, 0.0, -1.0], 1e4)
    path = np.array([[0.2, -0.1, 0.45], [0.4, 0.1, 0.45]])
    (table,) = workpiece_of(plane, size=[0.5, 0.3], thickness=0.04, path=path).solids
    assert table.kind == "box" and table.dims == (0.5, 0.3, 0.04) and table.name == "the table"
    np.testing.assert_allclose(
        table.transform[:3, 3], [0.3, 0.0, 0.43], atol=1e-12
    )  # below the top
    np.testing.assert_allclose(table.transform[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)  # depth
    np.testing.assert_allclose(table.transform[:3, 0], [1.0, 0.0, 0.0], atol=1e-12)  # 1st side
    assert table.beyond(np.array([0.55, 0.0, 0.45])) == pytest.approx(0.0)
    assert table.beyond(np.array([0.6, 0.0, 0.45])) == pytest.approx(0.05)
    (default,) = workpiece_of(plane).solids  # no path: at the plane's point, default size
    assert default.dims == (0.6, 0.6, THICKNESS)
    np.testing.assert_allclose(default.transform[:3, 3], [0.0, 0.0, 0.45 - THICKNESS / 2])


def test_each_surface_kind_has_its_solid() -> None:
    """Planes one box each; a ball; a pipe of its length; a height map's grid; a bowl none."""
    corner = Planes(
        [PlaneSurface([0.5, 0, 0.4], [1, 0, 0], 1e4), PlaneSurface([0.5, 0, 0.4], [0, 0, -1], 1e4)]
    )
    solids = workpiece_of(corner, size=[[0.3, 0.06], [0.3, 0.3]], thickness=[0.02, 0.05]).solids
    assert [s.name for s in solids] == ["the wall (plane 1)", "the table (plane 2)"]
    assert [s.dims for s in solids] == [(0.3, 0.06, 0.02), (0.3, 0.3, 0.05)]
    with pytest.raises(ConfigurationError, match="one per plane"):
        workpiece_of(corner, size=[[0.3, 0.3]] * 3)
    (ball,) = workpiece_of(Sphere([0.4, 0, 0.2], 0.15, 1e4)).solids
    assert ball.kind == "sphere" and ball.dims == (0.15,)
    pipe_surface = Cylinder([0.45, 0, 0.2], [0, 1, 0], 0.1, 1e4)
    (pipe,) = workpiece_of(pipe_surface, length=0.8).solids
    assert pipe.dims == (0.1, 0.8)
    np.testing.assert_allclose(pipe.transform[:3, 2], [0, 1, 0], atol=1e-12)  # along the axis
    assert pipe.beyond(np.array([0.45, 0.5, 0.3])) == pytest.approx(0.1)
    assert workpiece_of(Sphere([0, 0, 0], 0.3, 1e4, "inside")).solids == ()
    assert "inside" in workpiece_of(Sphere([0, 0, 0], 0.3, 1e4, "inside")).note


def test_height_field_is_the_grid_down_to_its_thickness() -> None:
    """The height map's solid has its grid: a bump is found where the grid has it, not mirrored."""
    h = np.zeros((8, 10))
    h[2, 7] = 0.03  # x index 2, y index 7
    surface = HeightMap(h, 0.02, origin=[0.1, -0.1])
    (field,) = workpiece_of(surface, thickness=0.04).solids
    assert field.dims == pytest.approx((0.14, 0.18, -0.04))
    shape, M = field.shape(), coal.Transform3s(field.transform[:3, :3], field.transform[:3, 3])

    def touches(x: float, y: float, z: float) -> bool:
        ball = coal.Transform3s(np.eye(3), np.array([x, y, z]))
        return bool(
            coal.collide(
                shape, M, coal.Sphere(0.004), ball, coal.CollisionRequest(), coal.CollisionResult()
            )
        )

    bump = (0.1 + 2 * 0.02, -0.1 + 7 * 0.02)
    assert touches(*bump, 0.02)  # inside the bump
    assert not touches(bump[0], -0.1 + 2 * 0.02, 0.02)  # y mirrored: flat there
    assert not touches(-0.1 + 0.1 + 0.12, bump[1], 0.02)  # x mirrored
    assert touches(0.15, 0.0, -0.03) and not touches(0.15, 0.0, -0.05)  # 4 cm thick


def test_a_link_above_the_table_has_its_hand_computed_clearance(boxes: Path) -> None:
    """The arm straight out at the shoulder's height: its upper arm is 8 cm above the table."""
    robot = _arm(boxes)
    table = workpiece_of(PlaneSurface([0.5, 0, 0.2], [0, 0, -1], 1e4), center=[0.5, 0, 0.2])
    check = LinkClearance(robot, table)
    assert check.tool == ["forearm"] and check.links == ["column", "upper_arm"]
    c = check.nearest(np.zeros(3))
    assert c is not None and c.link == "upper_arm" and c.solid == "the table"
    # the box's underside at z = 0.3 - 0.02 over a table top at z = 0.2
    assert c.distance == pytest.approx(0.08, abs=1e-9)


def test_an_elbow_through_the_table_is_found_and_named(boxes: Path) -> None:
    """The shoulder pitched 0.227 rad down puts the elbow's corner 0.95 cm into the table."""
    robot = _arm(boxes)
    table = workpiece_of(PlaneSurface([0.5, 0, 0.2], [0, 0, -1], 1e4), center=[0.5, 0, 0.2])
    check = LinkClearance(robot, table)
    a = 0.227
    q = np.array([0.0, a, -a])  # the forearm (the tool) level again
    c = check.nearest(q)
    assert c is not None and c.link == "upper_arm"
    # The elbow end's lowest corner, z = 0.3 - 0.4 sin a - 0.02 cos a = 0.1905, is the
    # deepest point (it enters through the top face, above the table's 5 cm underside).
    assert c.distance == pytest.approx(0.3 - 0.4 * np.sin(a) - 0.02 * np.cos(a) - 0.2, abs=1e-6)
    assert "link 'upper_arm' is" in check.breach(q, check.every - 1)
    assert check.breach(q, 0) == ""  # not a checked period (every 10 at 1 kHz)
    with pytest.raises(
        WorkpieceCollisionError,
        match=r"t = 0.500 s of the desired path, link 'upper_arm' is 0.95\d cm inside",
    ):
        check.check_path(np.array([0.0, 0.5]), np.array([np.zeros(3), q]))


def test_a_panda_through_its_table_is_found() -> None:
    """The panda's reference posture with a table at its shoulder: link 2 or 3 is inside."""
    robot = RobotModel.from_example_robot_data(
        "panda", "panda_hand_tcp", locked_joints=["panda_finger_joint1", "panda_finger_joint2"]
    )
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.reference_configuration)
    shoulder = data.oMi[robot.model.getJointId("panda_joint2")].translation
    plane = PlaneSurface(shoulder, [0, 0, -1], 1e4)
    check = LinkClearance(robot, workpiece_of(plane, size=[0.3, 0.3]))
    assert check.tool == ["panda_leftfinger", "panda_rightfinger"]
    c = check.nearest(robot.reference_configuration, base=False)
    assert c is not None and c.link in ("panda_link1", "panda_link2", "panda_link3")
    assert c.distance < -0.03
    low = LinkClearance(robot, workpiece_of(PlaneSurface([0.5, 0, 0.05], [0, 0, -1], 1e4)))
    clear = low.nearest(robot.reference_configuration)  # a table low in front of the arm
    assert clear is not None and clear.distance > 0.1


@pytest.mark.parametrize(
    ("arm", "frame", "locked", "tool", "hand"),
    [
        (
            "kinova",
            "j2s6s200_end_effector",
            [],
            ["j2s6s200_link_finger_1", "j2s6s200_link_finger_2"]
            + ["j2s6s200_link_finger_tip_1", "j2s6s200_link_finger_tip_2"],
            "j2s6s200_link_6",
        ),
        ("panda", "panda_hand_tcp", [], ["panda_leftfinger", "panda_rightfinger"], "panda_hand"),
        ("z1", "gripperMover", ["jointGripper"], ["gripperMover", "gripperStator"], "link06"),
        ("z1", "gripperStator", [], ["gripperMover", "gripperStator", "link06"], "link04"),
    ],
)
def test_the_tool_is_what_lies_beyond_the_wrist_at_its_tip(arm, frame, locked, tool, hand) -> None:
    """The links below the wrist at the tool's tip are the tool, fingers locked or moving.

    The kinova's fingers sit on links of their own 6 cm beside its frame; the panda's
    fingers and the z1's jaw (with its frame on the stator) move on joints of their own
    (not locked here); the hand behind the tip (4 cm behind the kinova's frame, 3.7 cm
    behind the panda's) is checked.
    """
    robot = RobotModel.from_example_robot_data(arm, frame, locked_joints=locked)
    check = LinkClearance(robot, workpiece_of(PlaneSurface([0.5, 0, 0], [0, 0, -1], 1e4)))
    assert check.tool == tool
    assert not set(tool) & set(check.links) and hand in check.links


def test_a_kinova_pressing_a_table_keeps_its_hand_out_of_it() -> None:
    """Its hand down on a table: the hand's clearance is its mesh's lowest vertex over the
    table (3.96 cm), so a table top 5 cm above the tool point has the hand 1.04 cm in,
    refused. The open fingers keep no clearance (they are the tool) but their tips, 2.4 mm
    past the frame and 10 cm beside it, are deeper than the tool point: refused too.
    """
    from hybridnn.model.ik import solve_start
    from hybridnn.model.tool_axis import tool_rotation
    from hybridnn.simulation.collisions import _erd_urdf

    kinova = RobotModel.from_example_robot_data("kinova", "j2s6s200_end_effector", "pose")
    point = np.array([0.4, 0.0, 0.2])
    down = tool_rotation([0, 0, -1], "x", kinova.kinematics(kinova.reference_configuration)[1])
    q = solve_start(kinova, point, down).q
    # the hand's own mesh (not its hull): its lowest vertex above the table's top
    dirs = list(kinova.source.package_dirs)
    mesh = pin.buildGeomFromUrdf(
        kinova.model, _erd_urdf("kinova"), pin.COLLISION, package_dirs=dirs
    )
    placed = mesh.createData()
    pin.updateGeometryPlacements(kinova.model, kinova.model.createData(), mesh, placed, q)
    hand = mesh.getGeometryId("j2s6s200_link_6_0")
    M = placed.oMg[hand]
    lowest = float((M.rotation @ mesh.geometryObjects[hand].geometry.vertices().T)[2].min())
    lowest += M.translation[2] - point[2]
    assert lowest == pytest.approx(0.0396, abs=1e-4)
    check = LinkClearance(kinova, workpiece_of(PlaneSurface(point, [0, 0, -1], 1e4)))
    c = check.nearest(q)
    assert c is not None and c.link == "j2s6s200_link_6"
    assert c.distance == pytest.approx(lowest, abs=1e-5)  # the hull is the mesh's own
    fingertip = r"tool link 'j2s6s200_link_finger_tip_\d' is 2.4\d mm deeper in the table"
    with pytest.raises(WorkpieceCollisionError, match=fingertip):
        check.check_path(np.array([0.0]), q[None])
    deep = check.contact.deepest(q)
    assert deep is not None and deep.across == pytest.approx(0.104, abs=2e-3)
    up = LinkClearance(kinova, workpiece_of(PlaneSurface(point + [0, 0, 0.05], [0, 0, -1], 1e4)))
    c = up.nearest(q)
    assert c is not None and c.link == "j2s6s200_link_6"
    assert c.distance == pytest.approx(lowest - 0.05, abs=1e-5)
    with pytest.raises(WorkpieceCollisionError, match=r"link 'j2s6s200_link_6' is 1.04 cm inside"):
        up.check_path(np.array([0.0]), q[None])


def test_a_path_that_drives_a_link_into_the_table_is_refused(boxes: Path) -> None:
    """Reaching out along the table, the upper arm meets its near edge at t = 2.1 s: refused."""
    with pytest.raises(ScenarioError, match=r"t = 2\.\d+ s of the desired path, link 'upper_arm'"):
        build_scenario(load_scenario(boxes / "table.toml"))
    built = build_scenario(load_scenario(boxes / "table.toml", ["duration=1.0"]))  # stops short
    assert built.limits.workpiece is not None and built.limits.workpiece.every == 10


def test_a_run_into_the_table_fails_named_when_it_happens(boxes: Path) -> None:
    """A run past the checked duration fails at the first checked period with the arm inside."""
    scenario = load_scenario(boxes / "table.toml", ["duration=1.0"])
    built = build_scenario(scenario)
    traj = run_scenario(scenario, duration=2.6, built=built)
    assert traj.meta["status"] == "failed"
    reason = traj.meta["reason"]
    assert "link 'upper_arm' is" in reason and "inside the table" in reason
    check = built.limits.workpiece
    assert check is not None
    # It stopped at a checked period (the state at its end is checked), and the states the
    # earlier checks saw (recorded at the start of the next period) were all clear.
    assert len(traj) % check.every == 0
    earlier = [traj.q[k + 1] for k in range(check.every - 1, len(traj) - 1, check.every)]
    assert all(check.nearest(q).distance >= 0.0 for q in earlier)
    assert 2.0 < traj.t[-1] < 2.5
    assert reason.startswith(f"t = {traj.t[-1]:.4f} s: ")
    assert traj.meta["workpiece"]["solids"][0]["dims"] == [0.7, 0.4, THICKNESS]


def test_scenario_keys_of_the_solid(boxes: Path) -> None:
    """Another kind's key is refused; a path off the table is refused; "none" skips the links."""
    with pytest.raises(ScenarioError, match=r"\[surface\] length = 0.5: is not a key of a plane"):
        build_scenario(load_scenario(boxes / "table.toml", ["surface.length=0.5"]))
    with pytest.raises(ScenarioError, match=r"\[surface\] size.*leaves the table .* at t = 0"):
        build_scenario(load_scenario(boxes / "table.toml", ["surface.size=[0.05, 0.05]"]))
    with pytest.raises(ScenarioError, match="clearance"):
        load_scenario(boxes / "table.toml", ["surface.clearance='some'"])
    built = build_scenario(load_scenario(boxes / "table.toml", ["surface.clearance='none'"]))
    assert built.limits.workpiece is None and built.workpiece is not None


def test_the_viewer_draws_the_table_that_is_checked(boxes: Path) -> None:
    """The scene's table is a box of the checked size and thickness, where it was checked."""
    scenario = load_scenario(boxes / "table.toml", ["duration=0.05"])
    built = build_scenario(scenario)
    traj = run_scenario(scenario, built=built)
    scene = RunScene.from_trajectory(traj)
    ((node, box, T, _),) = scene.workpiece_pieces()
    assert node == "hybridnn/surface" and isinstance(box, mg.Box)
    (checked,) = built.workpiece.solids
    assert box.lengths == [0.7, 0.4, THICKNESS] and list(checked.dims) == box.lengths
    np.testing.assert_allclose(T, checked.transform, atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [0.46, 0.0, 0.38 - THICKNESS / 2], atol=1e-12)
    # A run saved without its workpiece is drawn with the default one (0.6 x 0.6 m).
    del traj.meta["workpiece"]
    assert RunScene.from_trajectory(traj).workpiece_pieces()[0][1].lengths == [0.6, 0.6, THICKNESS]


def test_a_workpiece_round_trips_through_its_description() -> None:
    """A run stores its workpiece as JSON; the viewer reads back the same solids."""
    h = np.linspace(0.0, 0.02, 20).reshape(4, 5)
    pieces = [
        workpiece_of(PlaneSurface([0.4, 0, 0.3], [0.3, 0, -1], 1e4)),
        workpiece_of(HeightMap(h, 0.05), thickness=0.1),
    ]
    for w in pieces:
        back = Workpiece.from_dict(w.to_dict())
        (a,), (b,) = w.solids, back.solids
        assert (a.name, a.kind, a.dims) == (b.name, b.kind, b.dims)
        np.testing.assert_allclose(a.transform, b.transform)


@pytest.mark.parametrize(
    "example",
    sorted(
        p.name
        for p in EXAMPLES.glob("*.toml")
        if "three_link" not in p.name and "paper" not in p.name and "own_urdf" not in p.name
    ),
)
def test_every_shipped_arm_example_passes_the_check(example: str) -> None:
    """Each shipped example with an arm of collision geometry: no link inside its workpiece."""
    built = build_scenario(load_scenario(EXAMPLES / example))
    check = built.limits.workpiece
    assert check is not None and check.links
    assert all(c is None or c.distance >= 0.0 for c in [check.nearest(built.q0)])


def test_the_clearance_table_script_writes_its_rows() -> None:
    """examples/workpiece_clearance.py prints one row per example it is given."""
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / "workpiece_clearance.py"), "panda_table_circle"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    rows = [line for line in proc.stdout.splitlines() if line.startswith("| panda")]
    assert len(rows) == 1 and "the table (0.4 x 0.4 m, 0.05 m thick)" in rows[0]
    assert "panda_leftfinger, panda_rightfinger" in rows[0] and " cm, panda_hand" in rows[0]
