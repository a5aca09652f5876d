"""Defaults derived from the arm and the period, the stability check, soft start, rate limit."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from hybridnn import ScenarioError
from hybridnn.control.shaping import soft_ramp
from hybridnn.control.tuning import derive_defaults
from hybridnn.scenarios.build import build_scenario, load_scenario, parse_scenario, run_scenario
from hybridnn.scenarios.paper import build_case
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.studies.acceptance import (
    CELL_CLEARANCE,
    Arm,
    cell_scenario,
    place_cell,
    planar_arms,
    plane_normal,
    run_cell,
    work_posture,
)

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
UR5 = {
    "duration": 0.5,
    "robot": {"name": "ur5", "frame": "tool0", "task": "position"},
    # a 40 cm table: the ur5's upper arm is 2.5 cm inside a 60 cm one
    "surface": {
        "point": [0.4, 0.1, 0.3],
        "normal": [0.0, 0.0, -1.0],
        "stiffness": 1e4,
        "size": [0.4, 0.4],
    },
    "force": {"desired": 10.0},
}


@functools.cache
def _ur5_down() -> list[float]:
    """A ur5 posture with its tool at the table's point pointing down, as a cell has it
    (from its reference posture the tool points sideways, its forearm 8.7 cm in the table).
    """
    from hybridnn.model.ik import solve_start
    from hybridnn.model.robot import RobotModel
    from hybridnn.model.tool_axis import tool_rotation

    ur5 = RobotModel.from_example_robot_data("ur5", "tool0", "position")
    down = tool_rotation([0, 0, -1], "z", ur5.kinematics(ur5.reference_configuration)[1])
    return solve_start(ur5, UR5["surface"]["point"], down).q.tolist()


def _ur5(**controller: object) -> dict:
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in UR5.items()}
    data["robot"]["ik_seed"] = _ur5_down()
    data["controller"] = dict(controller)
    return data


def test_derived_defaults_are_rates_times_inertia() -> None:
    """At 1 kHz: Kd = 100 M(q0), lambda = 100, Fw = 100^2 / 6, a 0.2 s soft start."""
    M0 = np.array([[3.0, 1.0], [1.0, 1.0]])
    d = derive_defaults(M0, 1e-3, nq=2, force_max=20.0, effort=np.array([100.0, 50.0]))
    np.testing.assert_allclose(d.kd, 100.0 * M0)
    assert d.lam == pytest.approx(100.0) and d.fw == pytest.approx(1e4 / 6)
    assert d.soft_start == pytest.approx(0.2)
    np.testing.assert_allclose(d.torque_rate_limit, [2000.0, 1000.0])  # effort in 50 periods
    np.testing.assert_allclose(d.input_scale, [1, 1, 0.05, 1, 1, 1, 1])  # [r, F, q, q']
    np.testing.assert_allclose(d.output_gain, M0)
    slow = derive_defaults(M0, 1e-3, nq=2, kd=10.0 * np.eye(2))  # Fw follows Kd's slowest rate
    rates = np.linalg.eigvals(np.linalg.solve(M0, 10.0 * np.eye(2)))
    assert slow.fw == pytest.approx(rates.min() ** 2 / 6)


def test_soft_ramp_rate_against_finite_differences() -> None:
    """S(0) = 0, s(T) = 1 and s' is the derivative of s."""
    T, h = 0.2, 1e-7
    assert soft_ramp(0.0, T) == (0.0, 0.0) and soft_ramp(T, T) == (1.0, 0.0)
    for t in (0.01, 0.07, 0.1, 0.19):
        fd = (soft_ramp(t + h, T)[0] - soft_ramp(t - h, T)[0]) / (2 * h)
        assert soft_ramp(t, T)[1] == pytest.approx(fd, rel=1e-6)


def test_soft_start_first_torque_holds_the_arm() -> None:
    """At rest on the wall the soft start's first torque is G(q0); the paper's steps 1e3 N m."""
    _, paper, q0 = build_case("known")  # the paper's start: r(0) = -qr'(0)
    _, soft, _ = build_case("known", soft_start=0.2)
    v = np.zeros(2)
    step = paper.update(0.0, q0, v, [0.0]).tau
    held = soft.update(0.0, q0, v, [0.0]).tau
    G = paper.robot.terms(q0, v).G
    np.testing.assert_allclose(held, G, atol=1e-9)
    assert np.abs(step - G).max() > 500.0


def test_torque_rate_limit_is_honoured_and_needs_sampled_mode() -> None:
    """No torque changes faster than the limit; an explicit limit refuses continuous mode."""
    data = _ur5(compensator="nominal-nn", mass_scale=0.7, torque_rate_limit=200.0)
    traj = run_scenario(parse_scenario(data, "ur5"))
    rate = np.abs(np.diff(traj.tau, axis=0)).max() / 1e-3
    assert rate <= 200.0 * (1 + 1e-9)
    assert compute_metrics(traj)["torque_rate_peak"] <= 200.0 * (1 + 1e-9)
    data["simulation"] = {"mode": "continuous"}
    with pytest.raises(ScenarioError, match=r"torque_rate_limit = 200.0: .* needs \[simulation\]"):
        build_scenario(parse_scenario(data, "ur5"))


@pytest.mark.parametrize(
    ("controller", "extra", "message"),
    [
        (
            {"kd": 200.0},
            {},
            r"\[controller\] kd = 200.0: r decays at .* on joint 'wrist_\d_joint', too fast for "
            r"a 0.001 s control period .* kd_inertia = 100",
        ),
        ({"lambda": 2000.0}, {}, r"\[controller\] lambda = 2000.0: .* lambda <= 500 works"),
        (
            {"compensator": "nn", "kd_inertia": 20.0},
            {"network": {"fw": 5000.0}},
            r"\[network\] fw = 5000.0: the output layer's learning loop .* zeta = .* Fw <= ",
        ),
        (
            {},
            {"surface": {**UR5["surface"], "stiffness": 1e8}},
            r"\[surface\] stiffness = 100000000.0: the contact mode .* not damped",
        ),
    ],
)
def test_unstable_settings_are_refused_before_the_run(controller, extra, message) -> None:
    """One line: the key, the joint or the rate, and a value that works."""
    data = _ur5(**controller)
    data.update(extra)
    with pytest.raises(ScenarioError, match=message) as info:
        build_scenario(parse_scenario(data, "ur5.toml"))
    assert "\n" not in str(info.value)


def test_no_gains_given_any_arm_builds() -> None:
    """The defaults pass their own check on a light wrist (ur5) and a 15 kg link (paper arm)."""
    built = build_scenario(parse_scenario(_ur5(compensator="nominal-nn"), "ur5"))
    assert built.controller.lam == pytest.approx(100.0)
    M0 = built.controller.robot.terms(built.q0, np.zeros(6)).M
    np.testing.assert_allclose(built.controller.Kd, 100.0 * M0)


@pytest.mark.parametrize(("offset", "bound"), [(0.0, 1e-3), (0.01, 1e-2)])
def test_network_alone_learns_at_1khz_with_no_gains(offset: float, bound: float) -> None:
    """The paper's arm and task, network alone, sampled at 1 kHz, defaults: <= 1e-3 N / 1e-2 N."""
    scenario = load_scenario(
        EXAMPLES / "paper_wall_defaults.toml", [f"faults.start_offset={offset}"]
    )
    assert scenario.simulation.mode == "sampled"
    m = compute_metrics(run_scenario(scenario))
    assert m["status"] == "ok" and m["window_start"] == 5.0
    assert m["force_error_rms"] <= bound


@pytest.mark.parametrize(
    "arm",
    [
        Arm("panda", ("panda_finger_joint1", "panda_finger_joint2"), "panda_hand_tcp"),
        planar_arms()[1],
    ],
)
@pytest.mark.parametrize("compensator", ["known", "nominal 0.7 + nn"])
def test_acceptance_grid_subset(arm: Arm, compensator: str) -> None:
    """Two cells of the acceptance grid (a tilted plane), shortened: they pass its marks."""
    row = run_cell(arm, "tilted", compensator, duration=2.0)
    assert row["status"] == "ok", row["reason"]
    assert row["passed"] and row["effort_used"] < 1.0
    assert row["force_error_rms"] <= 0.01 * row["force_desired"]


@pytest.mark.parametrize(
    ("name", "frame", "locked", "plane"),
    [
        ("panda", "panda_hand_tcp", ["panda_finger_joint1", "panda_finger_joint2"], "tilted"),
        ("ur5", "tool0", [], "table"),
        ("kinova", "j2s6s200_end_effector", [], "table"),
        ("z1", "gripperStator", ["jointGripper"], "table"),
    ],
)
def test_a_cell_is_placed_with_its_tool_along_the_normal_clear_of_its_table(
    name: str, frame: str, locked: list[str], plane: str
) -> None:
    """The tool turned onto the normal, every link 1 cm clear of the table; a plane through
    the comfortable posture's tool point, the tool as it was, is 45-90 deg off the normal
    (and the ur5's, kinova's and z1's wrists inside their tables).
    """
    from hybridnn.model.robot import RobotModel
    from hybridnn.model.surface import PlaneSurface
    from hybridnn.model.tool_axis import approach_axis, axis_of
    from hybridnn.model.workpiece import workpiece_of
    from hybridnn.simulation.collisions import LinkClearance

    robot = RobotModel.from_example_robot_data(name, frame, "position", locked_joints=locked)
    placed = place_cell(robot, plane)
    position, rotation, _ = robot.kinematics(placed.q)
    np.testing.assert_allclose(position, placed.tool, atol=1e-6)
    assert axis_of(rotation, placed.tool_axis) @ placed.normal == pytest.approx(1.0, abs=1e-9)
    assert approach_axis(robot, placed.q)[1] < np.radians(5)  # the axis it points along
    table = workpiece_of(
        PlaneSurface(placed.tool, placed.normal, 1e4), size=placed.size, center=placed.tool
    )
    c = LinkClearance(robot, table).nearest(placed.q)
    assert c is not None and c.distance >= CELL_CLEARANCE
    q = work_posture(robot)  # the table through its tool point, the tool not turned
    tool, rotation, _ = robot.kinematics(q)
    normal = plane_normal(plane, tool, np.array([0.0, 0.0, -1.0]))
    assert axis_of(rotation, placed.tool_axis) @ normal < np.cos(np.radians(44))
    before = LinkClearance(robot, workpiece_of(PlaneSurface(tool, normal, 1e4), center=tool))
    old = before.nearest(q)
    assert old is not None and (plane == "tilted" or old.distance < -0.03)


def test_a_cell_scenario_builds_with_its_links_checked() -> None:
    """The kinova's table cell: a pose task on a table under its tool, checked along the path."""
    arm = Arm("kinova", (), "j2s6s200_end_effector")
    data = cell_scenario(arm, "table", "known", duration=2.0)
    assert data["robot"]["task"] == "pose" and data["robot"]["tool_axis"] == "x"
    assert data["surface"]["center"] == data["surface"]["point"]
    built = build_scenario(parse_scenario(data, "kinova"))
    check = built.limits.workpiece
    assert check is not None and check.path is not None and check.path.nearest is not None
    assert check.path.nearest.distance >= 0.0 and "j2s6s200_link_6" in check.links


def test_rate_limit_without_soft_start_is_refused() -> None:
    """The paper's start under the default rate limit would wind up: refused, naming both."""
    path = EXAMPLES / "paper_wall_defaults.toml"
    with pytest.raises(
        ScenarioError,
        match=r"soft_start = 0: the first command steps .* "
        r"torque-rate limit .* torque_rate_limit = \"none\"",
    ):
        build_scenario(load_scenario(path, ["controller.soft_start=0"]))
    built = build_scenario(
        load_scenario(path, ["controller.soft_start=0", "controller.torque_rate_limit='none'"])
    )
    assert built.controller.soft_start == 0.0 and built.controller.torque_rate_limit is None


@pytest.mark.parametrize("held", ["gravity", None])
def test_first_command_is_rate_limited_from_the_held_torque(held) -> None:
    """With a held torque the first command moves from it by at most one period's rate limit;
    without one, the first command is free (and here steps further).
    """
    from hybridnn import HybridController, PlaneSurface, two_link_planar
    from hybridnn.control.references import Hold, Sinusoid
    from hybridnn.scenarios.paper import start_configuration

    arm, q0 = two_link_planar(), start_configuration()
    wall = PlaneSurface([0.61, 0.0], [1.0, 0.0], 1e4)
    x0 = arm.kinematics(q0)[0]
    rate = 2000.0  # N m/s: 2 N m per 1 ms period
    ctrl = HybridController(
        arm, wall, Sinusoid(20.0), Hold(x0[:2]), compensator="known", period=1e-3,
        torque_rate_limit=rate, held_torque=held, soft_start=0.0, rest_posture=q0,
    )  # fmt: skip
    gravity = arm.terms(q0, np.zeros(2)).G
    ctrl.reset()
    tau = ctrl.step(ctrl.measurement(0.0, q0, np.zeros(2), np.array([0.0]))).tau
    step = np.abs(tau - gravity).max()
    if held is None:
        assert step > 2.0  # the known model's first command: gravity plus J^T of 20 N, unlimited
    else:
        assert step <= rate * 1e-3 + 1e-9
        ctrl.reset()  # and again after a reset
        tau = ctrl.step(ctrl.measurement(0.0, q0, np.zeros(2), np.array([0.0]))).tau
        assert np.abs(tau - gravity).max() <= rate * 1e-3 + 1e-9


PANDA = EXAMPLES / "panda_table_circle.toml"
#: The panda's hand (0.73 kg) and fingers (0.03 kg) twice in the model: 0.76 kg more than
#: the arm carries, as a URDF's hand on an arm that has none.
HEAVY_HAND = ["controller.compensator='nominal'", "controller.link_scales={panda_hand=2.0411}"]


@pytest.mark.parametrize("scale", [0.1, 0.3])
def test_a_soft_surface_told_softer_holds_with_the_defaults(scale: float) -> None:
    """1e3 N/m told 0.1 and 0.3 x: ok within 1.2 Fd (the stiffness estimate, the default).

    Without the estimate the controller, whose force loop then runs 1 / scale times faster
    than it believes, presses beyond the bound 1.5 Fd from rest.
    """
    sets = ["surface.stiffness=1e3", f"controller.stiffness_scale={scale}", "settle=0.5"]
    m = compute_metrics(run_scenario(load_scenario(PANDA, sets), duration=1.0))
    assert m["status"] == "ok" and m["force_peak_ratio"] <= 1.2
    assert m["settle_time"] is not None and m["force_error_rms"] < 1e-3
    if scale == 0.1:
        off = [*sets, "controller.stiffness_estimate=false"]
        told = compute_metrics(run_scenario(load_scenario(PANDA, off), duration=1.0))
        assert told["status"] == "failed" and told["force_peak_ratio"] > 1.5


def test_a_model_heavier_than_the_arm_touches_and_holds() -> None:
    """A known model 0.76 kg too heavy, from rest on the table: within 1 % of Fd, and held.

    Its gravity lifts the tool off the table; the force integral takes back what the arm
    does not follow of the force loop, in free space too (the former integral, engaged
    only within 2 % of Fd, left it hovering 0.11 mm above the table at 0 N).
    """
    traj = run_scenario(load_scenario(PANDA, [*HEAVY_HAND, "settle=0.5"]), duration=1.0)
    m = compute_metrics(traj)
    late = traj.t > 0.5
    assert m["status"] == "ok" and m["settle_time"] is not None and m["settle_time"] < 0.5
    assert np.abs(traj.force[late, 0] - 10.0).max() <= 0.1  # within 1 % of Fd after 0.5 s
    none = [*HEAVY_HAND, "settle=0.5", "controller.force_integral='none'"]
    paper = run_scenario(load_scenario(PANDA, none), duration=1.0)
    assert compute_metrics(paper)["status"] == "off-target" and paper.force[-1, 0] == 0.0
