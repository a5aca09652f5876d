"""RobotModel: Pinocchio against the closed form, the paper's properties, J', bad input."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ERD_ARMS, erd_arm, random_state

from hybridnn import (
    InvalidFrameError,
    InvalidJointError,
    RobotLoadError,
    RobotModel,
    ShapeError,
    TwoLinkClosedForm,
    UnknownRobotError,
    three_link_planar,
    two_link_planar,
)
from hybridnn.model.arms import robots_dir


def test_two_link_matches_closed_form(two_link: RobotModel) -> None:
    """Pinocchio's M, C, G, J, J', x equal the paper's closed form at 500 random states."""
    cf = TwoLinkClosedForm()
    rng = np.random.default_rng(1)
    worst = dict.fromkeys(["M", "C", "G", "J", "Jdot", "x"], 0.0)
    for _ in range(500):
        q, v = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5, 5, 2)
        a, b = two_link.terms(q, v), cf.terms(q, v)
        for key in worst:
            worst[key] = max(worst[key], float(np.abs(getattr(a, key) - getattr(b, key)).max()))
    assert max(worst.values()) < 1e-10, worst


def test_closed_form_g1_uses_c12() -> None:
    """G1's second term is m2 l2 g0 cos(q1 + q2), not the paper's printed cos(q2)."""
    cf = TwoLinkClosedForm()
    q = np.array([np.pi / 2, 0.0])  # cos(q1) = 0, cos(q2) = 1, cos(q1 + q2) = 0
    assert cf.G(q)[0] == pytest.approx(0.0, abs=1e-12)


def test_incorrect_model_differs() -> None:
    """The paper's incorrect-dynamics arm (m1 = 14, m2 = 10, l = 0.4432) matches its closed form."""
    r = two_link_planar((14.0, 10.0), (0.4432, 0.4432))
    cf = TwoLinkClosedForm(14.0, 10.0, 0.4432, 0.4432)
    q, v = np.array([0.3, 1.1]), np.array([0.4, -0.2])
    np.testing.assert_allclose(r.terms(q, v).M, cf.M(q), atol=1e-12)
    assert not np.allclose(r.terms(q, v).M, TwoLinkClosedForm().M(q))


ARMS = ["two_link", "three_link", *ERD_ARMS]


def _arm(name: str, task: str = "position") -> RobotModel:
    if name == "two_link":
        return two_link_planar(task="planar" if task == "position" else task)
    if name == "three_link":
        return three_link_planar(task="planar" if task == "position" else task)
    return erd_arm(name, task)


@pytest.mark.parametrize("name", ARMS)
def test_property_1_and_2(name: str) -> None:
    """M is SPD and M' - 2C is skew-symmetric (M' by central differences)."""
    robot = _arm(name)
    rng = np.random.default_rng(2)
    h = 1e-6
    for _ in range(10):
        q, v = random_state(robot, rng)
        t = robot.terms(q, v)
        assert np.allclose(t.M, t.M.T, atol=1e-12)
        assert np.linalg.eigvalsh(t.M).min() > 0
        Mp = robot.terms(robot.integrate(q, h * v), v).M
        Mm = robot.terms(robot.integrate(q, -h * v), v).M
        S = (Mp - Mm) / (2 * h) - 2 * t.C
        scale = max(1.0, np.abs(t.C).max())
        assert np.abs(S + S.T).max() < 1e-6 * scale, np.abs(S + S.T).max()


def _fits(name: str, task: str) -> bool:
    """Whether the arm has joints enough for the task's rows (the others are refused)."""
    return not (name == "two_link" and task != "planar") and not (
        name == "three_link" and task == "pose"
    )


@pytest.mark.parametrize(
    ("name", "task"),
    [(a, t) for a in ARMS for t in ("planar", "position", "pose") if _fits(a, t)],
)
def test_jdot_against_finite_differences(name: str, task: str) -> None:
    """J' equals (J(q + h q') - J(q - h q')) / 2h for planar, position and pose tasks."""
    robot = _arm(name, task)
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(5):
        q, v = random_state(robot, rng)
        t = robot.terms(q, v)
        Jp = robot.kinematics(robot.integrate(q, h * v))[2]
        Jm = robot.kinematics(robot.integrate(q, -h * v))[2]
        np.testing.assert_allclose(t.Jdot, (Jp - Jm) / (2 * h), atol=1e-7)
        assert t.J.shape == (robot.m, robot.nv)


def test_task_dimensions(two_link: RobotModel) -> None:
    """Planar, position and pose tasks have 2, 3 and 6 rows."""
    assert two_link.terms([0.1, 0.2], [0, 0]).J.shape == (2, 2)
    ur5 = erd_arm("ur5", "pose")
    assert ur5.terms(ur5.neutral(), np.zeros(6)).J.shape == (6, 6)
    assert erd_arm("panda").nv == 7  # fingers locked


def test_shipped_urdfs_found() -> None:
    """The shipped URDFs are found next to the package."""
    assert (robots_dir() / "two_link_planar.urdf").is_file()
    assert (robots_dir() / "three_link_planar.urdf").is_file()


def test_three_link_is_redundant(three_link: RobotModel) -> None:
    """The three-link arm has n = 3 joints and a 2-row task."""
    t = three_link.terms([0.1, 0.5, 0.3], [0, 0, 0])
    assert t.J.shape == (2, 3)
    assert np.linalg.matrix_rank(t.J) == 2


def test_urdf_string_and_spec_round_trip(two_link: RobotModel) -> None:
    """A model rebuilt from its spec (and from URDF text) gives the same M."""
    q, v = [0.4, 0.9], [0.1, 0.2]
    again = RobotModel.from_spec(two_link.spec())
    text = RobotModel.from_urdf_string(two_link.urdf_text(), "tool", "planar", gravity=(0, -9.8, 0))
    np.testing.assert_allclose(again.terms(q, v).M, two_link.terms(q, v).M)
    np.testing.assert_allclose(text.terms(q, v).G, two_link.terms(q, v).G)


# ---------------------------------------------------------------- bad input


def test_missing_file() -> None:
    """A missing URDF file is a RobotLoadError naming the path."""
    with pytest.raises(RobotLoadError, match="not found: .*nope.urdf"):
        RobotModel.from_urdf("/tmp/nope.urdf", "tool")


def test_malformed_xml_reports_parser_detail() -> None:
    """Malformed URDF text is a RobotLoadError with the parser's own words."""
    with pytest.raises(RobotLoadError, match="cannot parse URDF") as info:
        RobotModel.from_urdf_string("<robot name='x'><link name='a'></robot>", "a")
    assert "Error" in str(info.value) or "error" in str(info.value)
    assert len(str(info.value)) > len("cannot parse URDF string: ")


def test_unknown_frame_lists_frames() -> None:
    """An unknown frame raises InvalidFrameError listing the frames that exist."""
    with pytest.raises(InvalidFrameError, match="no frame 'hand'.*tool"):
        two_link_planar(task="planar").__class__.from_urdf(
            robots_dir() / "two_link_planar.urdf", "hand"
        )


def test_unknown_joint_to_lock() -> None:
    """Locking a joint the arm lacks raises InvalidJointError listing the joints."""
    with pytest.raises(InvalidJointError, match="no joint 'finger'.*joint1"):
        two_link_planar(locked_joints=["finger"])


@pytest.mark.parametrize(("q", "v", "what"), [([0.1], [0, 0], "q"), ([0, 0], [0, 0, 0], "v")])
def test_wrong_state_shape(two_link: RobotModel, q: list, v: list, what: str) -> None:
    """A q or q' of the wrong length is a ShapeError saying what was expected."""
    with pytest.raises(ShapeError, match=rf"expected {what} of shape \(2,\)"):
        two_link.terms(q, v)


def test_nan_state(two_link: RobotModel) -> None:
    """A NaN in q is a ShapeError."""
    with pytest.raises(ShapeError, match="non-finite"):
        two_link.terms([np.nan, 0.0], [0.0, 0.0])


def test_unknown_example_robot_data_name() -> None:
    """An unknown example-robot-data name raises UnknownRobotError listing valid names."""
    with pytest.raises(UnknownRobotError, match="unknown example-robot-data robot 'pandaa'.*panda"):
        RobotModel.from_example_robot_data("pandaa")


def test_unknown_task() -> None:
    """An unknown task is refused with the list of tasks."""
    from hybridnn import ConfigurationError

    with pytest.raises(ConfigurationError, match="planar, position, pose"):
        two_link_planar(task="orientation")  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ARMS)
def test_h_by_rnea_equals_matrices(name: str) -> None:
    """h(q, v, w, a) by two RNEA passes equals M a + C(q, v) w + G for every arm."""
    robot = _arm(name)
    rng = np.random.default_rng(8)
    for _ in range(5):
        q, v = random_state(robot, rng)
        w, a = rng.uniform(-1, 1, robot.nv), rng.uniform(-1, 1, robot.nv)
        t = robot.terms(q, v)
        expected = t.M @ a + t.C @ w + t.G
        np.testing.assert_allclose(
            robot.h(q, v, w, a), expected, atol=1e-10 * max(1, np.abs(expected).max())
        )


@pytest.mark.parametrize("name", ARMS)
def test_aba_agrees_with_crba_and_nle(name: str) -> None:
    """Pinocchio's ABA equals M^-1 (tau - C q' - G) from CRBA and the Coriolis matrix."""
    robot = _arm(name)
    rng = np.random.default_rng(9)
    for _ in range(5):
        q, v = random_state(robot, rng)
        tau = rng.uniform(-5, 5, robot.nv)
        t = robot.terms(q, v)
        expected = np.linalg.solve(t.M, tau - t.C @ v - t.G)
        np.testing.assert_allclose(
            robot.forward_dynamics(q, v, tau),
            expected,
            rtol=1e-8,
            atol=1e-8 * max(1.0, np.abs(expected).max()),
        )


def test_a_tool_offset_moves_the_task_point_along_the_frame() -> None:
    """``tool_offset``: the task's point is ``p + R d`` of the frame on the same body.

    Its Jacobian against finite differences; the offset kept by the spec.
    """
    offset = np.array([0.01, -0.02, 0.1])
    kw = dict(locked_joints=["panda_finger_joint1", "panda_finger_joint2"])
    bare = RobotModel.from_example_robot_data("panda", "panda_hand_tcp", "pose", **kw)
    probe = RobotModel.from_example_robot_data(
        "panda", "panda_hand_tcp", "pose", tool_offset=offset, **kw
    )
    assert probe.frame == "panda_hand_tcp" and probe.nv == bare.nv == 7
    assert probe.model.frames[probe.frame_id].name == "panda_hand_tcp_tool_point"
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = bare.reference_configuration + 0.3 * rng.standard_normal(bare.nq)
        p, R, _ = bare.kinematics(q)
        p2, R2, J2 = probe.kinematics(q)
        np.testing.assert_allclose(p2, p + R @ offset, atol=1e-12)
        np.testing.assert_allclose(R2, R, atol=1e-12)
        h = 1e-6  # the point's velocity Jacobian against finite differences
        fd = np.array(
            [
                (probe.kinematics(q + h * e)[0] - probe.kinematics(q - h * e)[0]) / (2 * h)
                for e in np.eye(probe.nq)
            ]
        ).T
        np.testing.assert_allclose(J2[:3], fd, atol=1e-7)
    again = RobotModel.from_spec(probe.spec())
    np.testing.assert_allclose(again.tool_offset, offset)
    q = bare.reference_configuration
    np.testing.assert_allclose(again.kinematics(q)[0], probe.kinematics(q)[0], atol=1e-12)
    with pytest.raises(ShapeError, match="tool_offset"):
        RobotModel.from_example_robot_data("panda", "panda_hand_tcp", tool_offset=[0.1, 0.0])
