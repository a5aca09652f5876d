"""Joints as joints: the table, the range check of runs and own loops, inspect, joints.png."""

from __future__ import annotations

import math
import re
import warnings

import matplotlib.pyplot as plt
import numpy as np
import pytest
from conftest import erd_arm

from hybridnn.cli.main import main
from hybridnn.control.hybrid import HybridController
from hybridnn.control.references import Line, constant
from hybridnn.exceptions import ShapeError
from hybridnn.model.curved import Cylinder
from hybridnn.model.joints import JointTable
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import PlaneSurface
from hybridnn.model.tool_axis import joint_behind_tool
from hybridnn.reports.plots import joints_figure
from hybridnn.scenarios.build import parse_scenario, run_scenario
from hybridnn.simulation.limits import arm_limits, joint_range_breach
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.path_errors import path_errors, surface_view
from hybridnn.simulation.trajectory import Trajectory
from hybridnn.studies.recorder import Recorder

KINOVA = "j2s6s200_joint_"
#: A kinova posture with its shoulder (joint 2) at 0.973 rad, 0.15 rad inside its range,
#: the tool pressing a wall ahead of it along the axis it points along; a line down the wall
#: folds the shoulder further.
FOLD_POSTURE = [-2.716, 0.973, 0.858, 1.829, 4.793, 1.383]
FOLD_DIRECTION = [0.289, 0.418, -0.861]


def _kinova() -> RobotModel:
    return erd_arm("kinova")


def test_the_kinova_has_six_joints_three_of_them_continuous() -> None:
    """Six rows in q's order, joints 1, 4, 6 continuous (two entries of q each), 2's range."""
    table = _kinova().joints
    assert (len(table), table.nq, table.nv) == (6, 9, 6)
    assert table.names == [f"{KINOVA}{i}" for i in range(1, 7)]
    continuous = [j.name for j in table if j.kind == "continuous"]
    assert continuous == [f"{KINOVA}1", f"{KINOVA}4", f"{KINOVA}6"]
    assert [j.q for j in table] == [0, 2, 3, 4, 6, 7]
    shoulder = table[f"{KINOVA}2"]
    assert shoulder.kind == "revolute" and shoulder.v == 1
    assert shoulder.lower == pytest.approx(0.82, abs=0.01)
    assert shoulder.upper == pytest.approx(5.46, abs=0.01)
    assert shoulder.effort == pytest.approx(80.0)
    assert table[f"{KINOVA}1"].lower is None and table[f"{KINOVA}1"].upper is None
    assert table.q_bounded().tolist() == [
        False,
        False,
        True,
        True,
        False,
        False,
        True,
        False,
        False,
    ]


def test_a_continuous_joint_is_read_as_its_angle_and_unwrapped_across_pi() -> None:
    """cos/sin -> one angle; a turn past pi goes on (3.4 rad), not back to -2.88."""
    table = _kinova().joints
    angles = np.linspace(3.0, 3.4, 9)
    positions = np.tile(np.array(FOLD_POSTURE), (angles.size, 1))
    positions[:, 0] = angles
    qs = np.array([table.configuration(p) for p in positions])
    assert qs[-1, 0] == pytest.approx(math.cos(3.4)) and qs[-1, 1] == pytest.approx(math.sin(3.4))
    wrapped = table.positions(qs)[:, 0]
    assert wrapped[-1] == pytest.approx(3.4 - 2 * math.pi)  # atan2's (-pi, pi]
    np.testing.assert_allclose(table.unwrapped(qs)[:, 0], angles, atol=1e-12)
    np.testing.assert_allclose(table.unwrapped(qs)[:, 1:], positions[:, 1:], atol=1e-12)
    with pytest.raises(ShapeError, match=r"expected q of shape \(9,\) or \(N, 9\)"):
        table.positions(np.zeros(6))


def test_the_reference_posture_is_read_inside_the_ranges() -> None:
    """example-robot-data's kinova posture has joint 3 at -1.57 rad: the same pose at 4.71."""
    robot = _kinova()
    positions = robot.joints.positions(robot.reference_configuration)
    assert positions[2] == pytest.approx(-math.pi / 2 + 2 * math.pi, abs=1e-3)
    assert np.nanmax(robot.joints.excess(positions)) < 0.0  # every joint inside its range


def test_a_run_stores_its_joints_per_joint() -> None:
    """joint_limits of the kinova are its six joints' ranges (None where continuous)."""
    limits = arm_limits(_kinova())
    lower, upper = limits["joint_limits"]
    assert len(lower) == len(upper) == 6
    assert lower[0] is None and upper[3] is None
    assert lower[1] == pytest.approx(0.8203, abs=1e-4) and upper[1] == pytest.approx(
        5.4629, abs=1e-4
    )
    assert JointTable.from_dict(limits["joints"]).nq == 9


def _fold_scenario() -> dict:
    robot = _kinova()
    q0 = robot.joints.configuration(np.array(FOLD_POSTURE))
    tool = robot.kinematics(q0)[0]
    wall = approach_axis_direction(robot, q0)
    return {
        "name": "kinova_fold",
        "duration": 2.0,
        "settle": 1.0,
        "robot": {
            "name": "kinova",
            "frame": "j2s6s200_end_effector",
            "task": "position",
            "q0": q0.tolist(),
        },
        # The links' check is off: along the task check's path the hand (link 6, 4 cm
        # behind the tool point) dips 0.4 mm into the wall at t = 1.18 s, where the
        # shoulder reaches its end; this run is to fail on the joint (the fingers, past
        # the frame, are the tool and need no such work-around).
        "surface": {
            "point": tool.tolist(),
            "normal": wall.tolist(),
            "stiffness": 1e4,
            "clearance": "none",
        },
        "force": {"desired": 10.0},
        "motion": {
            "type": "line",
            "start": tool.tolist(),
            "direction": FOLD_DIRECTION,
            "speed": 0.1,
        },
    }


def approach_axis_direction(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """The direction the tool points along at ``q``, away from its wrist."""
    _, offset, _ = joint_behind_tool(robot, q)
    return -offset / np.linalg.norm(offset)


def test_a_kinova_line_that_folds_the_shoulder_fails_naming_joint_and_time() -> None:
    """Joint 2 folded to 0.68 rad (its limit 0.82): failed, the joint, when and how deep.

    The path is within the arm's reach and ranges (the task check's inverse kinematics
    finds a way), the force error RMS is 0.5 uN; the controller's own null-space motion
    takes the shoulder past its end: before the check per joint, this run said ok.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the position task's free wrist is warned about
        traj = run_scenario(parse_scenario(_fold_scenario(), "kinova_fold"))
    m = compute_metrics(traj)
    assert m["status"] == "failed"
    match = re.match(
        r"t = ([\d.]+) s: joint 'j2s6s200_joint_2' at [\d.]+ rad is beyond its limit "
        r"\[0\.8203, 5\.463\] rad; deepest ([\d.]+) rad",
        m["reason"],
    )
    assert match is not None, m["reason"]
    assert float(match.group(1)) == pytest.approx(1.178, abs=0.05)  # when it left its range
    assert float(match.group(2)) == pytest.approx(0.679, abs=0.02)  # how far it folded
    shoulder = m["joint_limits"][1]
    assert shoulder["joint"] == f"{KINOVA}2" and shoulder["margin"] < -0.1
    assert m["joint_limits"][0]["margin"] is None  # joint 1 is continuous


def test_the_range_check_reads_continuous_joints_as_angles() -> None:
    """A continuous joint turning 4 rad breaks nothing; a revolute one past its end does."""
    table = _kinova().joints
    t = np.linspace(0.0, 1.0, 5)
    positions = np.tile(np.array(FOLD_POSTURE), (5, 1))
    positions[:, 0] += np.linspace(0.0, 4.0, 5)  # joint 1 turns past pi
    qs = np.array([table.configuration(p) for p in positions])
    assert joint_range_breach(table, t, qs) == ""
    positions[3:, 4] = 0.4  # joint 5 below its lower end 0.524
    qs = np.array([table.configuration(p) for p in positions])
    assert joint_range_breach(table, t, qs).startswith(
        "t = 0.7500 s: joint 'j2s6s200_joint_5' at 0.4 rad is beyond its limit [0.5236, 5.76] rad"
    )


def _kinova_controller() -> tuple[HybridController, np.ndarray]:
    robot = _kinova()
    q0 = robot.joints.configuration(np.array(FOLD_POSTURE))
    tool = robot.kinematics(q0)[0]
    table = PlaneSurface(tool, [0.0, 0.0, -1.0], 1e4)
    ctrl = HybridController(
        robot, table, constant(10.0), Line(tool, [-1.0, 0.0, 0.0], 0.1), rest_posture=q0
    )
    return ctrl, q0


def test_an_own_loop_beyond_a_joint_range_is_failed_by_name(tmp_path) -> None:
    """A Recorder of a kinova loop whose shoulder goes past its end says failed, named."""
    ctrl, q0 = _kinova_controller()
    table = ctrl.robot.joints
    rec = Recorder(ctrl, case="fold", window_start=0.0)
    v = np.zeros(6)
    for k in range(20):
        positions = np.array(FOLD_POSTURE)
        positions[1] -= 0.01 * k  # 0.973 -> 0.783: past 0.820 from k = 16
        q = table.configuration(positions, q0)
        out = ctrl.update(k * 1e-3, q, v, np.array([10.0]))
        rec.record(k * 1e-3, q, v, out, force=[10.0])
    m = rec.write(tmp_path / "fold", figures=False)
    assert m["status"] == "failed"
    assert m["reason"].startswith("t = 0.0160 s: joint 'j2s6s200_joint_2' at 0.813 rad")
    with pytest.raises(ShapeError, match=r"expected q of shape \(9,\).*cosine and sine"):
        rec.record(1.0, np.array(FOLD_POSTURE), v, out, force=[10.0])


def test_recorder_fail_still_works_and_says_what_replaces_it() -> None:
    """The removed Recorder.fail is back: a DeprecationWarning naming Recorder.stop, failed."""
    rec = Recorder(PlaneSurface([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 1e4))
    with pytest.warns(DeprecationWarning, match=r"Recorder\.fail.*use Recorder\.stop\(reason\)"):
        rec.fail("my loop's e-stop")
    assert rec.meta["status"] == "failed" and rec.meta["reason"] == "my loop's e-stop"
    rec.stop("another reason")
    assert rec.meta["reason"] == "another reason"


def test_inspect_kinova_shows_joints_their_ranges_and_a_real_posture(capsys) -> None:
    """joint_2 0.82..5.46, continuous joints without a range, a posture on the unit circle."""
    assert main(["inspect", "kinova"]) == 0
    out = capsys.readouterr().out
    assert "| j2s6s200_joint_2 | 0.82 | 5.46 | 0.628 | 80 | revolute [rad] |" in out
    assert "| j2s6s200_joint_1 | - | - | 0.628 | 40 | continuous [rad] |" in out
    assert out.count("| j2s6s200_joint_") == 6  # six joints, not nine entries of q
    posture = re.search(r"reference posture \(joint positions\) \[([^\]]*)\]", out)
    assert posture is not None and len(posture.group(1).split(",")) == 6
    seed = re.search(r"\nik_seed = \[([^\]]*)\]", out)
    assert seed is not None
    q = np.array([float(x) for x in seed.group(1).split(",")])
    table = _kinova().joints
    assert q.shape == (9,)
    for j in table:
        if j.kind == "continuous":  # a real configuration: cos^2 + sin^2 = 1
            assert q[j.q] ** 2 + q[j.q + 1] ** 2 == pytest.approx(1.0, abs=1e-3)
    assert np.nanmax(table.excess(table.positions(q))) < 0.0  # inside every range


def _trajectory(t, q, x, xd, force_desired, meta, nv=3) -> Trajectory:
    """A run's record of an arm of ``nv`` joints: ``q`` and positions given, ``F = Fd``."""
    n = len(t)
    zeros = np.zeros((n, nv))
    fd = np.full((n, 1), force_desired)
    arrays = {"t": t, "q": q, "v": zeros, "x": x, "x_desired": xd, "position": x}
    arrays.update(force=fd, force_desired=fd, force_measured=fd, tau=zeros)
    return Trajectory(**arrays, saturated=np.zeros(n, dtype=bool), meta=meta)


def test_joints_png_has_one_panel_and_one_line_per_joint_unwrapped_with_limits() -> None:
    """Six panels for the kinova's nine entries of q; joint 1 unwrapped past pi; 2's limit."""
    robot = _kinova()
    t = np.linspace(0.0, 1.0, 11)
    positions = np.tile(np.array(FOLD_POSTURE), (t.size, 1))
    positions[:, 0] = np.linspace(3.0, 3.5, t.size)  # past pi: atan2 would jump to -2.78
    positions[:, 1] = np.linspace(0.973, 0.7, t.size)  # past its end 0.82
    q = np.array([robot.joints.configuration(p) for p in positions])
    x = np.zeros((t.size, 3))
    traj = _trajectory(t, q, x, x, 10.0, {**arm_limits(robot), "status": "ok"}, nv=6)
    fig = joints_figure(traj, "kinova")
    try:
        assert len(fig.axes) == 6
        for ax, joint in zip(fig.axes, robot.joints, strict=True):
            mine = [line for line in ax.lines if line.get_label() == joint.name]
            assert len(mine) == 1 and ax.get_title(loc="left").startswith(joint.name)
        first = fig.axes[0].lines[0].get_ydata()
        np.testing.assert_allclose(first, positions[:, 0], atol=1e-12)  # unwrapped
        shoulder = fig.axes[1]
        limits = [line.get_ydata()[0] for line in shoulder.lines if line.get_label() == "_limit"]
        assert limits == [pytest.approx(0.8203, abs=1e-4)]  # the end it passes, drawn
        assert shoulder.get_title(loc="left").endswith("0.82 .. 5.46 rad, 0.12 beyond")
        assert fig.axes[0].get_title(loc="left").endswith("continuous, unwrapped")
    finally:
        plt.close(fig)


def test_position_errors_split_along_across_and_normal_on_a_table() -> None:
    """A line along +x on a table: 2 mm ahead, 3 mm to the left, 1.5 mm deep (1 mm is Fd/k)."""
    t = np.linspace(0.0, 1.0, 101)
    xd = np.c_[0.1 * t, np.zeros_like(t), np.zeros_like(t)]
    offset = np.array([0.002, 0.003, -0.0015])  # ahead, left (seen from above), into it
    table = PlaneSurface([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 1e4)
    meta = {"surface": table.to_dict()}
    traj = _trajectory(t, np.zeros((t.size, 3)), xd + offset, xd, 10.0, meta)
    err = path_errors(traj)
    np.testing.assert_allclose(err.along, 0.002, atol=1e-12)
    np.testing.assert_allclose(err.across, 0.003, atol=1e-12)
    np.testing.assert_allclose(err.normal, 0.0015 - 10.0 / 1e4, atol=1e-12)
    assert err.orientation is None and err.moving and err.free == 2
    view = surface_view(traj)
    assert view.kind == "table"
    np.testing.assert_allclose(view.desired, xd[:, :2], atol=1e-12)  # from above: x, y
    np.testing.assert_allclose(view.actual, xd[:, :2] + offset[:2], atol=1e-12)


def test_a_cylinder_is_unrolled_and_its_normal_is_local() -> None:
    """Round a pipe of radius 0.1 m at 1 rad/s: 0.1 m of arc; 1.2 mm deep along each normal."""
    pipe = Cylinder([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 0.1, 1e4)
    t = np.linspace(0.0, 1.0, 201)
    angles = 0.3 + t
    xd = np.array([pipe.surface_point(np.array([a, 0.02])) for a in angles])
    inward = np.array([pipe.normal_at(p) for p in xd])  # toward the axis: into the pipe
    x = xd + 0.0012 * inward
    traj = _trajectory(t, np.zeros((t.size, 3)), x, xd, 10.0, {"surface": pipe.to_dict()})
    err = path_errors(traj)
    np.testing.assert_allclose(err.normal, 0.0012 - 1e-3, atol=1e-9)
    np.testing.assert_allclose(err.along, 0.0, atol=1e-9)
    np.testing.assert_allclose(err.across, 0.0, atol=1e-9)
    view = surface_view(traj)
    assert view.kind == "cylinder"
    np.testing.assert_allclose(np.abs(view.desired[:, 0]), 0.1 * t, atol=1e-9)  # arc length
    np.testing.assert_allclose(view.desired[:, 1], 0.0, atol=1e-9)  # at one height
    np.testing.assert_allclose(view.actual, view.desired, atol=1e-9)  # the foot of each point
