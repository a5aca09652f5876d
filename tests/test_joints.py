"""Joints as joints: the table, the range check of runs and own loops, inspect, joints.png."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest
from conftest import erd_arm

from hybridnn.cli.main import main
from hybridnn.control.hybrid import HybridController
from hybridnn.control.references import Line, constant
from hybridnn.exceptions import ShapeError
from hybridnn.model.joints import JointTable
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import PlaneSurface
from hybridnn.scenarios.build import parse_scenario, run_scenario
from hybridnn.simulation.limits import arm_limits, joint_range_breach
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.studies.recorder import Recorder

KINOVA = "j2s6s200_joint_"
#: A kinova posture with its shoulder (joint 2) at 0.955 rad, 0.13 rad inside its range,
#: the tool pointing down 0.88 m out; a line toward the base folds the shoulder further.
FOLD_POSTURE = [1.466, 0.955, 2.259, -1.292, 3.433, 1.301]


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
    table = _kinova().joints
    q0 = table.configuration(np.array(FOLD_POSTURE))
    tool = _kinova().kinematics(q0)[0]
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
        "surface": {"point": tool.tolist(), "normal": [0.0, 0.0, -1.0], "stiffness": 1e4},
        "force": {"desired": 10.0},
        "motion": {
            "type": "line",
            "start": tool.tolist(),
            "direction": [-1.0, 0.005, 0.0],
            "speed": 0.1,
        },
    }


def test_a_kinova_line_that_folds_the_shoulder_fails_naming_joint_and_time() -> None:
    """Joint 2 folded to 0.57 rad (its limit 0.82): failed, the joint, when and how deep."""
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
    assert float(match.group(1)) == pytest.approx(0.743, abs=0.05)  # when it left its range
    assert float(match.group(2)) == pytest.approx(0.566, abs=0.02)  # how far it folded
    shoulder = m["joint_limits"][1]
    assert shoulder["joint"] == f"{KINOVA}2" and shoulder["margin"] < -0.2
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
        positions[1] -= 0.01 * k  # 0.955 -> 0.765: past 0.820 from k = 14
        q = table.configuration(positions, q0)
        out = ctrl.update(k * 1e-3, q, v, np.array([10.0]))
        rec.record(k * 1e-3, q, v, out, force=[10.0])
    m = rec.write(tmp_path / "fold", figures=False)
    assert m["status"] == "failed"
    assert m["reason"].startswith("t = 0.0140 s: joint 'j2s6s200_joint_2' at 0.815 rad")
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
