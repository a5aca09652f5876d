"""Many malformed scenario files and URDFs: each gets a clean, typed error."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hybridnn import HybridNNError, RobotLoadError, RobotModel, ScenarioError
from hybridnn.cli.main import main
from hybridnn.scenarios.build import SCHEMA, build_scenario, parse_scenario

VALID = {
    "duration": 0.05,
    "robot": {"urdf": "two_link_planar", "frame": "tool", "task": "planar"},
    "surface": {"point": [0.61, 0.0], "normal": [1.0, 0.0], "stiffness": 1e4},
    "force": {"desired": 20.0},
}

values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 5),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(-2, 2), max_size=4),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
sections = st.sampled_from([s for s in SCHEMA if s])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    section=sections,
    key=st.one_of(
        st.sampled_from(sorted({k for v in SCHEMA.values() for k in v})), st.text(max_size=6)
    ),
    value=values,
)
def test_any_bad_value_is_a_scenario_error(section: str, key: str, value) -> None:
    """Setting any key of any section to any value either loads or raises a HybridNNError."""
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in VALID.items()}
    data.setdefault(section, {})
    if value is None:
        data[section].pop(key, None)
    else:
        data[section][key] = value
    try:
        scenario = parse_scenario(data, "fuzz.toml")
    except ScenarioError as exc:
        assert "fuzz.toml" in str(exc)
        return
    try:
        build_scenario(scenario)
    except HybridNNError:
        pass


BROKEN_URDFS = [
    "",
    "not xml at all",
    "<robot>",
    "<robot name='r'><link name='a'/><joint name='j' type='revolute'><parent link='a'/>"
    "<child link='b'/></joint></robot>",
    "<robot name='r'><link name='a'><inertial><mass value='x'/></inertial></link></robot>",  # nv=0
    "<robot name='r'></robot>",
    "<robot name='r'><link name='a'/><link name='a'/></robot>",
    "<?xml version='1.0'?><robot name='r'><link name='a'></robot>",
    "<robot name='r'><joint name='j' type='weird'/></robot>",
]


@pytest.mark.parametrize("text", BROKEN_URDFS)
def test_broken_urdf_texts(text: str) -> None:
    """Each broken URDF text is a RobotLoadError, never a crash or another exception."""
    with pytest.raises(RobotLoadError):
        RobotModel.from_urdf_string(text, "a")


@pytest.mark.parametrize(
    ("toml", "needle"),
    [
        ("duration = 'long'", "duration = 'long': expected a number"),
        (
            "duration=1\n[robot]\nname = 'ur5'\nframe = 'tool9'\n[surface]\npoint=[0,0,0]\n"
            "normal=[0,0,1]\nstiffness=1e4\n[force]\ndesired=1",
            "no frame 'tool9'",
        ),
        (
            "duration = 1\n[robot]\nurdf = 'missing.urdf'\nframe = 't'\n[surface]\npoint=[0,0]\n"
            "normal=[1,0]\nstiffness=1e4\n[force]\ndesired=1",
            "URDF file not found",
        ),
        (
            "duration = 1\n[robot]\nurdf = 'two_link_planar'\nframe = 'tool'\nlocked_joints=['x']\n"
            "task='planar'\n[surface]\npoint=[0.61,0]\nnormal=[1,0]\nstiffness=1e4\n[force]\n"
            "desired=1",
            "no joint 'x'",
        ),
        (
            "duration = 1\n[robot]\nurdf = 'two_link_planar'\nframe = 'tool'\ntask='planar'\n"
            "[surface]\npoint=[0.61,0]\nnormal=[nan,0]\nstiffness=1e4\n[force]\ndesired=1",
            "entries must be finite",
        ),
        (
            "duration = 1\n[robot]\nurdf = 'two_link_planar'\nframe = 'tool'\ntask='planar'\n"
            "[surface]\npoint=[5,0]\nnormal=[1,0]\nstiffness=1e4\n[force]\ndesired=1",
            "cannot put 'tool' at the start",
        ),
    ],
)
def test_cli_bad_scenarios_one_clean_line(tmp_path, capsys, toml: str, needle: str) -> None:
    """From the CLI, each bad scenario is one 'hybridnn: error:' line, exit 2, no traceback."""
    path = tmp_path / "s.toml"
    path.write_text(toml)
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "-q"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and err.startswith("hybridnn: error:")
    assert needle in err


def test_task_with_more_rows_than_joints_refused() -> None:
    """A pose task on a 2-joint arm, or a 3-D position task on one, is refused up front."""
    from hybridnn import ConfigurationError, two_link_planar

    with pytest.raises(ConfigurationError, match=r"'pose' task has 6 rows but the arm has 2"):
        two_link_planar(task="pose")
    with pytest.raises(ConfigurationError, match=r"'position' task has 3 rows .* \(planar\)"):
        two_link_planar(task="position")


@pytest.mark.parametrize(
    ("mass", "inertia", "needle"),
    [
        ("-1.0", "0.01", "link 'l2' has mass -1.0: a mass must be finite and >= 0"),
        ("nan", "0.01", "link 'l2' has mass value='nan': not a finite number"),
        ("1.0", "-0.5", "link 'l2' has inertia"),
        ("0.0", "0.0", "joint 'j2' moves no mass"),
    ],
)
def test_non_physical_links_refused(mass: str, inertia: str, needle: str) -> None:
    """Negative, NaN or massless links are refused, naming the link or the joint."""
    from hybridnn import ConfigurationError

    error = RobotLoadError if mass == "nan" else ConfigurationError  # NaN: a malformed URDF

    def link(name: str, m: str, i: str) -> str:
        return (
            f"<link name='{name}'><inertial><mass value='{m}'/><inertia ixx='{i}' ixy='0' "
            f"ixz='0' iyy='{i}' iyz='0' izz='{i}'/></inertial></link>"
        )

    xml = (
        "<robot name='r'><link name='base'/>" + link("l1", "1.0", "0.01") + link("l2", mass, inertia)
        + "<joint name='j1' type='revolute'><parent link='base'/><child link='l1'/>"
        "<axis xyz='0 0 1'/><limit lower='-3' upper='3' effort='10' velocity='1'/></joint>"
        "<joint name='j2' type='revolute'><parent link='l1'/><child link='l2'/>"
        "<origin xyz='0.3 0 0'/><axis xyz='0 0 1'/>"
        "<limit lower='-3' upper='3' effort='10' velocity='1'/></joint></robot>"
    )  # fmt: skip
    with pytest.raises(error, match=needle.replace("(", r"\(")):
        RobotModel.from_urdf_string(xml, "l2", "planar")


def test_frame_shared_by_a_fixed_joint_and_a_body() -> None:
    """z1's gripperStator names a fixed joint and a link: the link's frame is taken."""
    import pinocchio as pin

    z1 = RobotModel.from_example_robot_data("z1", "gripperStator", locked_joints=["jointGripper"])
    assert z1.model.frames[z1.frame_id].type == pin.FrameType.BODY


def test_ik_names_a_gripper_joint_at_its_limit() -> None:
    """An IK start that fails because the panda's fingers sit at a limit suggests locking them."""
    from hybridnn.model.ik import UnreachableStartError, solve_start

    panda = RobotModel.from_example_robot_data("panda", "panda_hand_tcp")
    tool = panda.kinematics(panda.reference_configuration)[0]
    with pytest.raises(UnreachableStartError, match=r"panda_finger_joint1.*locked_joints"):
        solve_start(panda, tool + [0.0, 0.0, -0.05])


def test_time_must_be_finite_and_not_go_back() -> None:
    """The controller refuses a NaN time and a time before the last step, weights untouched."""
    from hybridnn import ShapeError
    from hybridnn.scenarios.paper import build_case

    _, ctrl, q0 = build_case("nn")
    ctrl.update(0.0, q0, [0.0, 0.0], 0.0)
    ctrl.update(0.001, q0, [0.0, 0.0], 0.0)
    w = ctrl.get_state()
    with pytest.raises(ShapeError, match="time must be finite"):
        ctrl.update(float("nan"), q0, [0.0, 0.0], 0.0)
    with pytest.raises(ShapeError, match=r"time went back: 0.0005 s after 0.001 s"):
        ctrl.update(0.0005, q0, [0.0, 0.0], 0.0)
    np.testing.assert_array_equal(ctrl.get_state(), w)


def test_negative_desired_force_refused() -> None:
    """A desired force that dips below zero on a push-only contact is refused, naming the key."""
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in VALID.items()}
    data["force"] = {"desired": 20.0, "amplitude": -25.0}
    with pytest.raises(ScenarioError, match=r"\[force\] amplitude = -25.0: .* down to -5 N"):
        build_scenario(parse_scenario(data, "s.toml"))


def test_q0_far_off_the_surface_refused() -> None:
    """A given q0 that puts the tool 5 cm off the wall is refused with what is allowed."""
    from hybridnn.scenarios.paper import start_configuration

    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in VALID.items()}
    data["robot"]["q0"] = start_configuration(0.56, 0.0).tolist()
    with pytest.raises(
        ScenarioError,
        match=r"\[robot\] q0 = .*: puts 'tool' 5 cm off the surface \(allowed: from 1 cm",
    ):
        build_scenario(parse_scenario(data, "s.toml"))
    data["robot"]["q0"] = start_configuration(0.605, 0.0).tolist()  # 5 mm off: an approach
    assert build_scenario(parse_scenario(data, "s.toml")).q0.shape == (2,)
