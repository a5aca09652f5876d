"""Scenario files, the IK start, redundant arms, pose tasks and the examples."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hybridnn import ScenarioError
from hybridnn.model.ik import UnreachableStartError, solve_start
from hybridnn.model.surface import PlaneSurface
from hybridnn.scenarios.build import (
    SCHEMA,
    build_scenario,
    load_scenario,
    parse_scenario,
    run_scenario,
)
from hybridnn.simulation.metrics import compute_metrics

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

FULL = """
name = "full"
duration = 0.2
settle = 0.1
[simulation]
dt = 0.001
mode = "sampled"
control_period = 0.002
max_torque = 1e5
max_weight_norm = 1e6
[robot]
urdf = "three_link_planar"
frame = "tool"
task = "planar"
locked_joints = []
q0 = [0.7, -1.0, -1.05]
ik_seed = [0.7, -1.0, -1.05]
tool_axis = "z"
gravity = [0.0, -9.8, 0.0]
[surface]
type = "plane"
point = [0.61, 0.0]
normal = [2.0, 0.0]
stiffness = 1e4
[force]
desired = 20.0
amplitude = -10.0
omega = 1.0
phase = 0.0
[motion]
type = "line"
start = [0.61, -0.1]
direction = [0.0, 1.0]
speed = 0.1
length = 0.5
profile = "trapezoid"
ramp = 0.2
[controller]
type = "hybridnn"
lambda = 100.0
kd = [20.0, 20.0, 20.0]
compensator = "nominal-nn"
mass_scale = 0.8
link_scales = { link1 = 1.1 }
damping_threshold = 0.02
max_damping = 0.02
torque_limit = 500.0
torque_rate_limit = "urdf"
soft_start = 0.05
force_filter = 100.0
stiffness_scale = 1.0
[network]
hidden = 4
fw = 2.0
gv = 20.0
init_scale = 0.01
seed = 3
law = "e"
kappa = 0.001
max_norm = 1000.0
output_scale = "inertia"
input_scale = "force"
[faults]
start_offset = 0.0
force_noise = 0.01
force_bias = 0.0
seed = 1
step_time = 5.0
step_duration = 0.1
step_distance = 0.002
surface_half_size = 2.0
payload_mass = 0.0
payload_time = 0.0
[nullspace]
gain = 1.0
rest = [0.7, -1.0, -1.05]
"""


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_every_key_is_honoured(tmp_path) -> None:
    """A scenario using every documented key loads, builds and runs (sampled, 2 ms)."""
    scenario = load_scenario(_write(tmp_path, FULL))
    as_dict = scenario.to_dict()
    for section, keys in SCHEMA.items():
        given = as_dict[section] if section else {k: as_dict[k] for k in keys}
        assert set(given) == set(keys)
    built = build_scenario(scenario)
    ctrl = built.controller
    assert ctrl.period == 0.002 and ctrl.network is not None and ctrl.network.hidden == 4
    np.testing.assert_allclose(ctrl.surface.normal, [1.0, 0.0, 0.0])  # normalised
    np.testing.assert_allclose(np.diag(ctrl.Kd), 20.0)
    assert ctrl.force_ref(np.pi / 2).value[0] == pytest.approx(10.0)  # 20 - 10 sin(t)
    traj = run_scenario(scenario, built=built)
    assert traj.meta["status"] == "ok" and traj.meta["control_period"] == 0.002
    assert len(traj) == 100
    assert (
        ctrl.network.law == "e"
        and ctrl.torque_limit is not None
        and ctrl.force_filter.cutoff == 100
    )
    noise = traj.force_measured[:, 0] - traj.force[:, 0]
    assert 0.005 < noise.std() < 0.02  # force_noise = 0.01 N


@pytest.mark.parametrize(
    ("patch", "message"),
    [
        (
            ("[force]", "[force]\nwanted = 3"),
            r"\[force\] wanted = 3: unknown key; allowed: desired",
        ),
        (('task = "planar"', 'task = "joint"'), r"\[robot\] task = 'joint': allowed: planar"),
        (
            ("stiffness = 1e4", "stiffness = -1.0"),
            r"\[surface\] stiffness = -1.0: must be finite and > 0",
        ),
        (("stiffness = 1e4", 'stiffness = "hard"'), r"stiffness = 'hard': expected a number"),
        (("normal = [2.0, 0.0]", "normal = [0.0, 0.0]"), r"\[surface\] normal .* non-zero"),
        (('compensator = "nominal-nn"', 'compensator = "pid"'), r"compensator = 'pid': allowed"),
        (
            ("kd = [20.0, 20.0, 20.0]", "kd = -5"),
            r"\[controller\] kd = -5: must be finite and > 0",
        ),
        (
            ("lambda = 100.0", "lambda = 0.0"),
            r"\[controller\] lambda = 0.0: must be finite and > 0",
        ),
        (("[nullspace]", "[posture]"), r"unknown section \[posture\]; sections: \[simulation\]"),
        (("desired = 20.0", ""), r"\[force\] desired is required"),
        (("speed = 0.1", ""), r"a line needs direction and speed, or end and time"),
        (("duration = 0.2", "duration = -1"), r"duration = -1: must be finite and > 0"),
        (("q0 = [0.7, -1.0, -1.05]", "q0 = [0.7, nan, 1]"), r"q0 = .*: entries must be finite"),
    ],
)
def test_bad_scenarios_name_key_value_and_allowed(tmp_path, patch, message) -> None:
    """Each bad key or value gives a ScenarioError naming the file, key, value and rule."""
    old, new = patch
    assert old in FULL
    path = _write(tmp_path, FULL.replace(old, new, 1))
    with pytest.raises(ScenarioError, match=message) as info:
        build_scenario(load_scenario(path))  # value ranges: checked by the constructors
    assert str(path) in str(info.value)


def test_toml_syntax_error_and_missing_file(tmp_path) -> None:
    """Broken TOML and a missing file are ScenarioErrors with the path."""
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(_write(tmp_path, "duration = = 3"))
    with pytest.raises(ScenarioError, match="scenario file not found"):
        load_scenario(tmp_path / "none.toml")


def test_overrides(tmp_path) -> None:
    """--set style overrides are applied before the checks."""
    path = _write(tmp_path, FULL)
    s = load_scenario(path, ["controller.compensator='known'", "duration=0.5"])
    assert s.controller.compensator == "known" and s.duration == 0.5
    with pytest.raises(ScenarioError, match="compensator = 'x': allowed"):
        load_scenario(path, ["controller.compensator=x"])


def test_ik_start_lands_on_surface_with_tool_axis_along_normal() -> None:
    """Without q0, the panda's tool starts on the table with its z axis along the normal."""
    scenario = load_scenario(EXAMPLES / "panda_table_circle.toml")
    built = build_scenario(scenario)
    robot = built.plant.robot
    pos, rot, _ = robot.kinematics(built.q0)
    surface = built.plant.surface
    assert abs(surface.penetration(pos)) < 1e-6
    assert rot[:, 2] @ surface.normal == pytest.approx(1.0, abs=1e-6)
    lo, hi = robot.lower_limits, robot.upper_limits
    assert np.all(built.q0 > lo + 0.01 * (hi - lo)) and np.all(built.q0 < hi - 0.01 * (hi - lo))


def test_unreachable_start(three_link) -> None:
    """A start beyond the arm's reach raises UnreachableStartError with the best residual."""
    with pytest.raises(UnreachableStartError, match="cannot put 'tool' at the start position"):
        solve_start(three_link, [2.0, 0.0], seeds=3)


def test_unreachable_surface_in_scenario(tmp_path) -> None:
    """A scenario whose start is out of reach fails at build time with the reason."""
    text = FULL.replace("q0 = [0.7, -1.0, -1.05]\n", "").replace(
        "start = [0.61, -0.1]", "start = [3.0, 0.0]"
    )
    text = text.replace("point = [0.61, 0.0]", "point = [3.0, 0.0]")
    with pytest.raises(UnreachableStartError, match="best residual"):
        build_scenario(load_scenario(_write(tmp_path, text)))


def test_nullspace_motion_does_not_disturb_force_or_position(tmp_path) -> None:
    """A posture pull moves the joints, not the task errors, and J-(q' - qd') -> 0."""
    base = (
        FULL.replace("force_noise = 0.01", "force_noise = 0.0")
        .replace("force_filter = 100.0\n", "")
        .replace('compensator = "nominal-nn"', 'compensator = "known"')
        .replace('mode = "sampled"', 'mode = "continuous"')
        .replace("duration = 0.2", "duration = 3.0")
        # the paper's law at the touch: the touch cap's slower loading under this file's low
        # Kd (20) leaves a transient of 1e-3 N past 1 s, which the posture term shifts
        .replace("[controller]\n", '[controller]\ntouch_speed = "none"\n')
    )
    runs = {}
    for gain in (0.0, 5.0):
        text = base.replace("gain = 1.0", f"gain = {gain}").replace(
            "rest = [0.7, -1.0, -1.05]", "rest = [0.9, -1.2, -0.8]"
        )
        s = load_scenario(_write(tmp_path, text, f"g{gain}.toml"))
        runs[gain] = run_scenario(s)
    a, b = runs[0.0], runs[5.0]
    assert np.abs(a.q[-1] - b.q[-1]).max() > 0.05  # the posture term moved the joints
    late = a.t > 1.0  # after the transient of r(0), which J- qd'(0) changes
    np.testing.assert_allclose(a.force[late], b.force[late], atol=1e-6)
    np.testing.assert_allclose(a.x[late], b.x[late], atol=1e-8)
    fa, fb = compute_metrics(a, window_start=1.0), compute_metrics(b, window_start=1.0)
    assert fa["force_error_rms"] < 1e-5 and fb["force_error_rms"] < 1e-5
    assert abs(fa["position_error_rms"] - fb["position_error_rms"]) < 1e-8
    assert b.diagnostics["nullspace_error"][-1] < 1e-6 < b.diagnostics["nullspace_error"][10]


def test_orientation_error_rate_against_finite_differences() -> None:
    """d/dt log3(R Rd^T) = Jlog3(E) E^T omega along a ur5 joint path."""
    from hybridnn import RobotModel
    from hybridnn.model.rotations import orientation_error, tool_axis_rotation

    ur5 = RobotModel.from_example_robot_data("ur5", "tool0", "pose")
    Rd = tool_axis_rotation([0.3, 0.0, -1.0])
    q0 = np.array([-0.4, -1.5, 1.8, -2.1, -1.4, 1.1])
    v = np.array([0.3, -0.2, 0.4, 0.5, -0.3, 0.6])
    h = 1e-6
    _, R, J = ur5.kinematics(q0)
    e0, D = orientation_error(R, Rd)
    ep = orientation_error(ur5.kinematics(q0 + h * v)[1], Rd)[0]
    em = orientation_error(ur5.kinematics(q0 - h * v)[1], Rd)[0]
    np.testing.assert_allclose(D @ (J[3:] @ v), (ep - em) / (2 * h), atol=1e-7)
    assert np.linalg.norm(e0) > 0.1  # far from zero error: Jlog3 is not the identity here


def test_pose_qr_ddot_against_finite_differences() -> None:
    """Qr'' of a ur5 pose task (orientation rows included) equals central differences."""
    from hybridnn import RobotModel
    from hybridnn.control.hybrid import HybridController
    from hybridnn.control.references import Line, constant
    from hybridnn.model.rotations import tool_axis_rotation

    ur5 = RobotModel.from_example_robot_data("ur5", "tool0", "pose")
    q0 = np.array([-0.4, -1.5, 1.8, -2.1, -1.4, 1.1])
    v0 = np.array([0.3, -0.2, 0.4, 0.5, -0.3, 0.6])
    normal = np.array([0.3, 0.0, -1.0]) / np.linalg.norm([0.3, 0.0, -1.0])
    surface = PlaneSurface(ur5.kinematics(q0)[0] - 0.002 * normal, normal, 1e4)  # in contact
    ctrl = HybridController(
        ur5,
        surface,
        constant(10.0),
        Line([0.5, 0, 0.35], [0, 1, 0], 0.1),
        compensator="known",
        orientation=tool_axis_rotation([0, 0.2, -1]),
    )

    def out(s: float):
        q = q0 + s * v0
        return ctrl.evaluate(
            ctrl.measurement(0.5 + s, q, v0, [surface.force(ur5.kinematics(q)[0])])
        )

    h = 1e-6
    mid, plus, minus = out(0.0), out(h), out(-h)
    assert np.abs(mid.qr_dot).max() > 0.1
    np.testing.assert_allclose(
        mid.qr_ddot, (plus.qr_dot - minus.qr_dot) / (2 * h), rtol=1e-5, atol=1e-5
    )


@pytest.mark.parametrize("name", sorted(p.stem for p in EXAMPLES.glob("*.toml")))
def test_examples_run(name: str) -> None:
    """Each example scenario builds and runs 0.3 s without failing, pressing on its surface."""
    scenario = load_scenario(EXAMPLES / f"{name}.toml")
    traj = run_scenario(scenario, duration=0.3)
    m = compute_metrics(traj, window_start=0.2)
    assert m["status"] == "ok", m["reason"]
    assert traj.force[-1, 0] > 1.0


def test_parse_scenario_dict() -> None:
    """A scenario can come from a dict (the parsed TOML) as well as a file."""
    s = parse_scenario(
        {
            "duration": 1.0,
            "robot": {"urdf": "two_link_planar", "frame": "tool", "task": "planar"},
            "surface": {"point": [0.61, 0], "normal": [1, 0], "stiffness": 1e4},
            "force": {"desired": 20.0},
        }
    )
    assert s.controller.compensator == "nominal-nn" and s.motion.type == "hold"


def test_docs_document_every_key() -> None:
    """The docs' key table is the one generated from SCHEMA (docs match the code)."""
    from hybridnn.scenarios.build import schema_markdown

    page = (EXAMPLES.parent / "docs" / "scenario-keys.md").read_text()
    assert schema_markdown() in page


def test_set_option_is_named_in_errors(tmp_path) -> None:
    """A bad value given with --set names the option, not the file."""
    path = _write(tmp_path, FULL)
    with pytest.raises(ScenarioError, match=r"^--set controller.lambda=-1: \[controller\] lambda"):
        build_scenario(load_scenario(path, ["controller.lambda=-1"]))
    with pytest.raises(
        ScenarioError, match=r"^--set network.law=x: \[network\] law = 'x': allowed"
    ):
        load_scenario(path, ["network.law=x"])
    with pytest.raises(ScenarioError, match=r"\[controller\] lambda = 0.0"):  # from the file
        build_scenario(
            load_scenario(_write(tmp_path, FULL.replace("lambda = 100.0", "lambda = 0.0")))
        )


def test_defaults_are_the_constructors() -> None:
    """Scenario defaults that a constructor also has are that constructor's (one source)."""
    import inspect

    from hybridnn.control.hybrid import HybridController
    from hybridnn.control.network import LAWS, Network
    from hybridnn.simulation.loop import MODES, simulate

    ctrl = inspect.signature(HybridController).parameters
    net = inspect.signature(Network).parameters
    assert SCHEMA["controller"]["lambda"].default == ctrl["lam"].default is None  # derived
    assert SCHEMA["controller"]["kd"].default == ctrl["kd"].default is None
    assert SCHEMA["controller"]["soft_start"].default == ctrl["soft_start"].default is None
    assert SCHEMA["network"]["fw"].default is None  # derived from Kd (the paper's: Network's)
    assert f"the paper: {net['Fw'].default:g}" in SCHEMA["network"]["fw"].meaning
    assert SCHEMA["network"]["hidden"].default == net["hidden"].default
    assert (
        SCHEMA["simulation"]["dt"].default == inspect.signature(simulate).parameters["dt"].default
    )
    assert SCHEMA["network"]["law"].choices == LAWS
    assert SCHEMA["simulation"]["mode"].choices == MODES


def test_python_api_refuses_wrong_argument_types(tmp_path) -> None:
    """load_scenario refuses a string of overrides and a non-path, with the library's error."""
    path = _write(tmp_path, FULL)
    with pytest.raises(ScenarioError, match="overrides must be a list of strings"):
        load_scenario(path, "controller.kd=5")  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match="scenario path must be a str or Path"):
        load_scenario(3)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("override", "needle"),
    [
        ("robot.frame='foo'", "[robot] frame = 'foo': no frame 'foo' in the model; frames: "),
        (
            "robot.locked_joints=['x']",
            "[robot] locked_joints = ['x']: no joint 'x' in the model; joints: ",
        ),
        ("robot.urdf='none.urdf'", "[robot] urdf = 'none.urdf': URDF file not found: "),
    ],
)
def test_arm_errors_name_the_key(tmp_path, override: str, needle: str) -> None:
    """A wrong frame, locked joint or URDF names the option (or file), the section and the key."""
    path = EXAMPLES / "paper_wall.toml"
    with pytest.raises(ScenarioError) as info:
        build_scenario(load_scenario(path, [override]))
    assert str(info.value).startswith(f"--set {override}: ") and needle in str(info.value)


def test_a_normal_run_warns_of_nothing() -> None:
    """A shortened run of an example is recorded and logged, not warned of."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        traj = run_scenario(EXAMPLES / "paper_wall.toml", duration=0.3)
    assert traj.meta["window_start"] == pytest.approx(0.1)  # a third of the run


def test_torque_figure_names_the_urdf_joints_and_their_limits(tmp_path) -> None:
    """torques.png's curves are named as the URDF names the joints; a share panel shows limits."""
    from matplotlib.image import imread

    from hybridnn.reports.plots import joint_labels, plot_torques

    traj = run_scenario(EXAMPLES / "paper_wall.toml", duration=0.2)
    assert joint_labels(traj, 2) == ["joint1", "joint2"]
    assert traj.meta["effort_limits"] == [1000.0, 1000.0]
    img = imread(plot_torques(traj, tmp_path / "torques.png"))
    assert img.shape[0] > 600  # two panels: torques, and their share of the effort limits


def _table_scenario(arm: str, frame: str, point: list[float], **robot) -> dict:
    """A pose task pressing 10 N down on a table at ``point`` (its normal -z), held."""
    return {
        "duration": 0.15,
        "settle": 0.1,
        "robot": {"name": arm, "frame": frame, "task": "pose", **robot},
        "surface": {"point": point, "normal": [0.0, 0.0, -1.0], "stiffness": 1e4},
        "force": {"desired": 10.0},
        "motion": {"type": "hold", "start": point},
        "controller": {"compensator": "known"},
    }


def test_the_tool_axis_check_is_made_at_the_real_start() -> None:
    """The kinova's reference posture has its tool z up: a q0 with z down is accepted.

    Its tool z pointing up (the reference posture as q0) is refused, naming the axis and
    the angle, with advice that keeps the table (no other normal).
    """
    from hybridnn import RobotModel
    from hybridnn.control.feasibility import InfeasibleTaskError, check_task
    from hybridnn.control.references import Hold, constant
    from hybridnn.model.tool_axis import tool_rotation

    kinova = RobotModel.from_example_robot_data("kinova", "j2s6s200_end_effector", "pose")
    up = kinova.kinematics(kinova.reference_configuration)[1]
    assert up[:, 2] @ [0.0, 0.0, 1.0] > 0.999  # the reference posture: tool z up
    point = np.array([0.45, 0.0, 0.25])
    table = PlaneSurface(point, [0.0, 0.0, -1.0], 1e4)
    down = tool_rotation(table.normal, "z", up)
    q0 = solve_start(kinova, point, down, seeds=40).q
    checked = check_task(kinova, table, constant(10.0), Hold(point), q0, 0.1, orientation=down)
    assert checked.q.shape == (6, 9)  # accepted: six samples of the 9 coordinates
    start = kinova.reference_configuration
    at_top = PlaneSurface(kinova.kinematics(start)[0], [0.0, 0.0, -1.0], 1e4)
    with pytest.raises(InfeasibleTaskError) as info:
        check_task(
            kinova,
            at_top,
            constant(10.0),
            Hold(at_top.point),
            start,
            0.1,
            orientation=tool_rotation(at_top.normal, "z", up),
            tool_axis="z",
        )
    message = str(info.value)
    assert message.startswith("at the start, the tool's 'z' axis [0.0, 0.0, 1.0] is 180 deg")
    assert "[robot] tool_axis = 'x'" in message and "sign" not in message
    assert info.value.param == "normal"


def test_a_kinova_pose_task_presses_a_table_from_above() -> None:
    """Tool axis x (the kinova's hand points along it), seeded pointing down: ok, from above.

    Pressing with its frame is refused (its open fingertips, 2.4 mm past it, would touch
    first); with the tool point at the tip (``tool_offset``) the run holds 10 N: the tool
    1 mm into the table (below its top), the table pushing the tool up, the wrist 16 cm
    above the tool.
    """
    from hybridnn import RobotModel
    from hybridnn.model.tool_axis import joint_behind_tool, tool_rotation
    from hybridnn.simulation.collisions import tip_offset

    kinova = RobotModel.from_example_robot_data("kinova", "j2s6s200_end_effector", "pose")
    point = [0.4, 0.0, 0.2]
    down = tool_rotation(
        [0.0, 0.0, -1.0], "x", kinova.kinematics(kinova.reference_configuration)[1]
    )
    seed = solve_start(kinova, point, down).q
    data = _table_scenario(
        "kinova", "j2s6s200_end_effector", point, tool_axis="x", ik_seed=seed.tolist()
    )
    with pytest.raises(ScenarioError, match=r"'j2s6s200_link_finger_tip_\d' is 2\.44 mm deeper"):
        build_scenario(parse_scenario(data))
    offset = tip_offset(kinova)
    assert offset is not None and offset[0] == pytest.approx(2.44e-3, abs=1e-5)
    data["robot"]["tool_offset"] = offset.tolist()
    scenario = parse_scenario(data)
    built = build_scenario(scenario)  # every check on: the fingers at the tool point's level
    traj = run_scenario(scenario, built=built)
    assert traj.meta["status"] == "ok"
    robot = built.hybrid.robot
    tool, rotation, _ = robot.kinematics(traj.q[-1])
    assert rotation[:, 0] @ [0.0, 0.0, -1.0] > 1 - 1e-6  # the hand points down
    assert 0.0 < 0.2 - tool[2] < 2e-3  # below the table's top: pressing into it from above
    assert traj.force[-1, 0] == pytest.approx(1e4 * (0.2 - tool[2]), rel=1e-6)
    assert traj.force[-1, 0] == pytest.approx(10.0, abs=0.5)
    _, behind, _ = joint_behind_tool(robot, traj.q[-1])
    assert behind[2] == pytest.approx(0.16 + offset[0], abs=1e-3)  # the wrist above the tool


def test_a_pose_tasks_tool_axis_is_chosen_the_z1_approaches_along_x() -> None:
    """The z1's frame points along x: with z it is refused naming z; tool_axis = "x" and
    the tool point at the jaw's tip build.
    """
    data = _table_scenario("z1", "gripperMover", [0.35, 0.0, 0.05], locked_joints=["jointGripper"])
    with pytest.raises(UnreachableStartError) as info:
        build_scenario(parse_scenario(data))
    assert "the tool's 'z' axis along [0.0, 0.0, -1.0], with 2% margin" in str(info.value)
    assert str(info.value).endswith(
        "or put the axis the tool points along (away from its wrist) on the normal: "
        "[robot] tool_axis = 'x'"
    )
    data["robot"]["tool_axis"] = "x"
    # its jaw reaches 10 cm past the frame: pressing with the frame it would touch first
    with pytest.raises(ScenarioError, match=r"tool link 'gripperMover' is 49\.9 mm deeper"):
        build_scenario(parse_scenario(data))
    from hybridnn import RobotModel
    from hybridnn.simulation.collisions import tip_offset

    z1 = RobotModel.from_example_robot_data(
        "z1", "gripperMover", "pose", locked_joints=["jointGripper"]
    )
    offset = tip_offset(z1)
    assert offset is not None and offset[0] > 0.05 and np.allclose(offset[1:], 0.0)
    data["robot"]["tool_offset"] = offset.tolist()
    built = build_scenario(parse_scenario(data))  # every check on, the links' clearance too
    position, rotation, _ = built.hybrid.robot.kinematics(built.q0)
    assert rotation[:, 0] @ [0.0, 0.0, -1.0] == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(position, [0.35, 0.0, 0.05], atol=1e-6)


@pytest.mark.parametrize("name", ["z", "x", "y", "-z", "-x", "-y"])
def test_tool_rotation_puts_the_named_axis_on_the_normal(name: str) -> None:
    """Each tool axis along the normal, a rotation, nearest the reference; z as before."""
    from hybridnn.model.rotations import tool_axis_rotation
    from hybridnn.model.tool_axis import TOOL_AXES, axis_of, tool_rotation

    assert name in TOOL_AXES
    normal = np.array([0.3, -0.2, -1.0]) / np.linalg.norm([0.3, -0.2, -1.0])
    reference = tool_axis_rotation([0.1, 0.2, 1.0], [0.0, 1.0, 0.0])
    R = tool_rotation(normal, name, reference)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(axis_of(R, name), normal, atol=1e-12)
    if name == "z":
        np.testing.assert_array_equal(R, tool_axis_rotation(normal, reference[:, 0]))


def test_ik_limits_are_per_joint_not_per_cosine() -> None:
    """A continuous joint's cos/sin are no range: the kinova with them at 0 rad has margin."""
    from hybridnn import RobotModel
    from hybridnn.model.ik import limit_margin, limited_velocity_rows

    kinova = RobotModel.from_example_robot_data("kinova", "j2s6s200_end_effector", "pose")
    iq, iv = limited_velocity_rows(kinova)
    assert iq.tolist() == [2, 3, 6] and iv.tolist() == [1, 2, 4]  # joints 2, 3, 5
    q = kinova.reference_configuration.copy()
    q[[0, 1, 4, 5, 7, 8]] = [1.0, 0.0, 1.0, 0.0, 1.0, 0.0]  # joints 1, 4, 6 at 0 rad
    lo, hi = kinova.lower_limits[iq], kinova.upper_limits[iq]
    expected = np.min(np.minimum(q[iq] - lo, hi - q[iq]) / (hi - lo))
    assert limit_margin(kinova, q) == pytest.approx(expected, abs=1e-15) and expected > 0.05
