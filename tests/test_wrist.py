"""A wrist force/torque sensor: what it reads, what the controller takes from it, runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import erd_arm

from hybridnn import ConfigurationError, RobotModel, ScenarioError
from hybridnn.control.wrist import WristCompensation
from hybridnn.model.curved import Cylinder, ImplicitSurface, Sphere
from hybridnn.model.heightmap import HeightMap
from hybridnn.model.surface import Planes, PlaneSurface
from hybridnn.model.tool import identify_tool, tool_wrench
from hybridnn.model.wrist import Tool, WristMount
from hybridnn.scenarios.build import build_scenario, load_scenario, run_scenario
from hybridnn.simulation.loop import simulate
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.wrist_sensor import WristChannel, WristSignal

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
CIRCLE = EXAMPLES / "panda_table_circle.toml"
SPHERE = EXAMPLES / "ur5_sphere_wrist.toml"  # the ur5 with a 0.8 kg tool up a ball
PIPE = EXAMPLES / "ur5_pipe_helix.toml"
TILTED = EXAMPLES / "ur5_tilted_plane.toml"
PLANTS = ("pinocchio", "mujoco")
#: The ur5's flange sensor with the 0.8 kg tool of examples/ur5_sphere_wrist.toml.
UR5_TOOL = Tool(0.8, (0.0, 0.05, 0.0), (0.002, 0.002, 0.001))
UR5_SENSOR = [
    "sensor.type='wrist'",
    "sensor.frame='wrist_3_link'",
    f"sensor.tool_mass={UR5_TOOL.mass}",
    f"sensor.tool_com={list(UR5_TOOL.com)}",
    f"sensor.tool_inertia={list(UR5_TOOL.inertia)}",
]
TOOL = Tool(1.0, (0.01, -0.02, 0.06), (0.002, 0.003, 0.001))
#: The panda's sensor between its hand and a 1 kg tool (examples/wrist_sensor.py's).
SENSOR = [
    "sensor.type='wrist'",
    "sensor.frame='panda_hand'",
    "sensor.tool_mass=1.0",
    "sensor.tool_com=[0.0,0.0,0.06]",
    "sensor.tool_inertia=[0.002,0.002,0.001]",
    "sensor.noise=0.05",
    "sensor.bandwidth=100.0",
    "sensor.offset=2.0",
    "settle=0.5",
]


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    return erd_arm("panda", "pose")


def _mount(robot: RobotModel) -> WristMount:
    return WristMount(robot, "panda_hand", (0.0, 0.0, 0.01), (0.1, -0.2, 0.3), TOOL)


def _state(robot: RobotModel, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.lower_limits, robot.upper_limits)
    return q, rng.standard_normal(robot.nv), rng.standard_normal(robot.nv)


def test_the_reading_is_what_the_arm_feels_from_the_tool(panda) -> None:
    """Eq. (1) against RNEA: the tool as a body of the arm needs ``J_S^T (-w_read)`` more."""
    mount = _mount(panda)
    q, v, a = _state(panda)
    with_tool = panda.copy(payload=mount.payload())
    extra = pin.rnea(with_tool.model, with_tool.data, q, v, a) - pin.rnea(
        panda.model, panda.data, q, v, a
    )
    pin.computeJointJacobians(panda.model, panda.data, q)
    J = pin.getJointJacobian(panda.model, panda.data, mount.joint, pin.LOCAL)
    in_joint = mount.placement.act(pin.Force(mount.reading(q, v, a, None)))
    np.testing.assert_allclose(extra, J.T @ -in_joint.vector, atol=1e-10)


def test_at_rest_it_reads_the_weight_of_the_closed_form(panda) -> None:
    """Pinocchio's reading at rest is [`tool_wrench`][]'s ``(m g_S, c x m g_S)``."""
    mount = _mount(panda)
    q, _, _ = _state(panda, 1)
    rest = np.zeros(panda.nv)
    closed = tool_wrench(mount.rotation(q), TOOL.mass, TOOL.com, panda.gravity)
    np.testing.assert_allclose(mount.reading(q, rest, rest, None), closed, atol=1e-12)


def test_the_contact_comes_back_from_the_reading(panda) -> None:
    """``contact_wrench`` inverts Eq. (1) for any state and contact wrench."""
    mount = _mount(panda)
    for seed in range(3):
        q, v, a = _state(panda, seed)
        w = np.random.default_rng(10 + seed).standard_normal(6)
        back = mount.contact_wrench(q, v, a, mount.reading(q, v, a, w))
        np.testing.assert_allclose(back, w, atol=1e-12)


def test_identification_from_the_sensor_finds_the_tool(panda) -> None:
    """Static readings through the electronics (offset 2 N): the tool's mass and com back."""
    mount = _mount(panda)
    channel = WristChannel(
        mount, WristSignal(offset=2.0), WristCompensation(mount, [[0, 0, 1]], 1e-3), 1e-3
    )
    rest = np.zeros(panda.nv)
    qs = [_state(panda, s)[0] for s in range(6)]
    est = identify_tool(
        [mount.rotation(q) for q in qs], [channel.read(q, rest, rest) for q in qs], panda.gravity
    )
    assert est.mass == pytest.approx(TOOL.mass, rel=1e-9)
    np.testing.assert_allclose(est.com, TOOL.com, atol=1e-9)
    np.testing.assert_allclose(est.force_offset, 2.0, atol=1e-9)


def test_the_electronics_filter_offset_drift_and_saturate(panda) -> None:
    """A step through the low-pass, a drift, a range."""
    mount = _mount(panda)
    period, bw = 1e-3, 100.0
    signal = WristSignal(drift=0.5, bandwidth=bw, limit=50.0)
    channel = WristChannel(mount, signal, WristCompensation(mount, [[0, 0, 1]], period), period)
    zero, step = np.zeros(6), np.full(6, 10.0)
    channel.sample(zero, 0.0)  # the filter settled at zero
    alpha = 1.0 - np.exp(-2.0 * np.pi * bw * period)
    for k in range(1, 4):
        out = channel.sample(step, 1.0)
        np.testing.assert_allclose(out, 10.0 * (1 - (1 - alpha) ** k) + 0.5, rtol=1e-12)
    assert channel.sample(np.full(6, 500.0), 0.0).max() == 50.0


def test_a_bad_reading_becomes_nan_and_bad_input_is_refused(panda) -> None:
    """NaN and at-range readings are NaN measurements (the guard holds); zero() checks."""
    mount = _mount(panda)
    comp = WristCompensation(mount, [[0.0, 0.0, -1.0]], 1e-3, limit=100.0)
    q, v, _ = _state(panda)
    assert np.isnan(comp.measurement(0.0, q, v, np.full(6, np.nan)).force).all()
    at_range = np.r_[100.0, np.zeros(5)]
    assert np.isnan(comp.measurement(1e-3, q, v, at_range).wrench).all()
    good = comp.measurement(2e-3, q, v, np.zeros(6))
    assert np.isfinite(good.force).all() and good.wrench.shape == (6,)
    with pytest.raises(ConfigurationError, match=r"readings of shape \(k, 6\)"):
        comp.zero(q, [np.zeros(5)])
    with pytest.raises(ConfigurationError, match="must be a finite number or 6"):
        WristCompensation(mount, [[0.0, 0.0, -1.0]], 1e-3, offset=[1.0, 2.0])
    with pytest.raises(ConfigurationError, match="not in the arm's model"):
        WristMount(panda, "no_such_frame")


def test_compensation_keeps_the_panda_within_its_force_and_off_it_fails() -> None:
    """The 1 kg tool, 2 N offset, 0.05 N noise, 100 Hz: on holds, off does not."""
    on = compute_metrics(run_scenario(load_scenario(CIRCLE, SENSOR), duration=1.5))
    assert on["status"] == "ok" and on["force_error_rms"] < 0.05 and on["force_peak"] < 10.3
    off_sets = [*SENSOR, "sensor.compensate=false", "sensor.zero=false"]
    off = compute_metrics(run_scenario(load_scenario(CIRCLE, off_sets), duration=1.5))
    # the reading is the true force less the tool's 9.8 N and the 2 N offset: the force
    # integral brings the reading to Fd by pressing 21.8 N, and the force bound stops it
    assert off["status"] == "failed" and "beyond its bound 15 N" in off["reason"]


def test_bad_samples_of_the_wrist_sensor_never_reach_the_torque() -> None:
    """NaN samples are held; too many in a row stop the run, named, the torque finite."""
    sets = [*SENSOR, "faults.bad_sample_rate=0.9", "faults.seed=3"]
    traj = run_scenario(load_scenario(CIRCLE, sets), duration=0.5)
    assert traj.meta["status"] == "failed" and "bad force samples in a row" in traj.meta["reason"]
    assert np.isfinite(traj.tau).all()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["simulation.mode='continuous'"], 'needs \\[simulation\\] mode = "sampled"'),
        (["faults.force_noise=0.1"], r"\[faults\] force_noise describe the other sensor"),
        (["sensor.tool_inertia=[0.1,-0.1,0.1]"], r"\[sensor\] tool_inertia = .*>= 0 on each axis"),
        (["sensor.frame='nope'"], "not in the arm's model"),
    ],
)
def test_a_wrist_sensor_the_scenario_cannot_have_is_refused(extra, message) -> None:
    with pytest.raises(ScenarioError, match=message):
        build_scenario(load_scenario(CIRCLE, [*SENSOR, *extra]))


def test_the_wrist_sensor_on_mujoco_carries_the_tool_and_holds_the_force() -> None:
    """MuJoCo's model gets the tool's 1 kg; compensated, the circle holds as on the built-in."""
    mujoco = [*SENSOR, "simulation.plant='mujoco'"]
    with_tool = build_scenario(load_scenario(CIRCLE, mujoco), 0.1).plant.model
    without = build_scenario(load_scenario(CIRCLE, ["simulation.plant='mujoco'"]), 0.1).plant.model
    assert with_tool.body_mass.sum() - without.body_mass.sum() == pytest.approx(1.0, abs=1e-12)
    m = compute_metrics(run_scenario(load_scenario(CIRCLE, mujoco), duration=1.5))
    assert m["status"] == "ok" and m["force_error_rms"] < 0.05 and m["force_peak"] < 10.3


def _unit(*xyz: float) -> np.ndarray:
    v = np.array(xyz, dtype=float)
    return v / np.linalg.norm(v)


def _surfaces_at(x: np.ndarray) -> dict[str, object]:
    """Every kind of contact through the point ``x``, a curved one's anchor far from it."""
    n0, n1 = _unit(1.0, 2.0, -3.0), _unit(-2.0, 1.0, 0.5)
    c = x + 0.1 * _unit(0.0, 1.0, 1.0)
    X, Y = np.meshgrid(x[0] - 0.05 + 0.02 * np.arange(16), x[1] - 0.1 + 0.02 * np.arange(11))
    return {
        "plane": PlaneSurface(x, n0, 1e4),
        "planes": Planes([PlaneSurface(x, n0, 1e4), PlaneSurface(x, n1, 1e4)]),
        "sphere": Sphere(x + 0.1 * _unit(1.0, 1.0, 0.5), 0.1, 1e4),
        "cylinder": Cylinder(x + 0.1 * _unit(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), 0.1, 1e4),
        "heightmap": HeightMap(
            (x[2] + 2.0 * (X - x[0]) ** 2).T, 0.02, (x[0] - 0.05, x[1] - 0.1), 1e4
        ),
        "implicit": ImplicitSurface(
            lambda y: 0.01 - float((y - c) @ (y - c)),
            lambda y: -2.0 * (y - c),
            1e4,
            c + [0, 0, 0.1],
        ),
    }


@pytest.mark.parametrize("kind", ["plane", "planes", "sphere", "cylinder", "heightmap", "implicit"])
def test_the_measured_force_is_along_the_normal_where_the_tool_is(panda, kind) -> None:
    """Each surface kind: the force split along the normal at the tool, not at the anchor.

    The true contact wrench pushes ``F`` along each normal at the tool point (with a drag
    across them and a torque); the compensated reading gives ``F`` back (1e-9 N) where a
    curved surface's normal there is more than 0.3 rad from its anchor's.
    """
    mount = _mount(panda)
    q, v, _ = _state(panda, 4)
    rest = np.zeros(panda.nv)
    x = mount.contact(q, rest, rest, np.zeros(6))[1]
    surface = _surfaces_at(x)[kind]
    curved = not isinstance(surface, PlaneSurface | Planes)
    N = surface.normal_at(x)[None, :] if curved else surface.normals
    if curved:
        assert np.arccos(N[0] @ surface.normals[0]) > 0.3
    F = np.array([7.5, 4.0])[: len(N)]
    drag = np.cross(N[0], N[-1]) if len(N) > 1 else np.cross(N[0], _unit(0.3, -0.4, 0.8))
    w = np.r_[N.T @ F + 1.3 * drag / np.linalg.norm(drag), 0.1, -0.2, 0.05]
    comp = WristCompensation(mount, surface, 1e-3)
    m = comp.measurement(0.0, q, v, mount.reading(q, v, rest, w))
    np.testing.assert_allclose(m.force, F, atol=1e-9)
    np.testing.assert_allclose(m.wrench, w, atol=1e-9)


def _pressed(file: Path, coords: list[float], radius: float, plant: str) -> np.ndarray:
    """The start posture of ``file``'s path at ``coords`` on its surface of ``radius``."""
    sets = [*UR5_SENSOR, f"motion.coords={coords}", f"surface.radius={radius}"]
    return build_scenario(load_scenario(file, [*sets, f"simulation.plant='{plant}'"]), 0.01).q0


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("file", [SPHERE, PIPE], ids=["sphere", "cylinder"])
def test_at_rest_on_a_curved_surface_the_wrist_reads_the_true_force(file, plant) -> None:
    """Pressed 1 mm in, 0.5 rad round the surface from the path's start (its anchor).

    The posture that puts the tool on a surface 1 mm smaller, 0.5 rad further round, on
    the plant of the path's own surface: its contact force (about 10 N) is what the
    wrist sensor's measurement gives, 1e-9 N, on both plants.
    """
    scenario = load_scenario(file, [*UR5_SENSOR, "sensor.zero=false"])
    start, radius = list(scenario.motion.coords), scenario.surface.radius
    built = build_scenario(
        load_scenario(file, [*UR5_SENSOR, "sensor.zero=false", f"simulation.plant='{plant}'"]),
        0.01,
    )
    q = _pressed(file, [start[0] + 0.5, start[1]], radius - 1e-3, plant)
    plant_ = built.plant
    contact = plant_.contact(q, 0.0, np.zeros(plant_.nv))
    surface = built.hybrid.surface
    turned = np.arccos(surface.normal_at(contact.position) @ surface.normals[0])
    assert turned == pytest.approx(0.5, abs=0.02) and contact.force[0] > 9.0
    channel = plant_.sensor()
    assert isinstance(channel, WristChannel)
    m = channel.measure(plant_, 0.0, q, np.zeros(plant_.nv), contact)
    np.testing.assert_allclose(m.force, contact.force, atol=1e-9)


def _normal_turn(traj, center: np.ndarray, axis: np.ndarray | None = None) -> float:
    """How far the surface's normal under the tool turned over a run [rad]."""
    u = traj.position[[0, -1]] - center
    if axis is not None:
        u = u - np.outer(u @ axis, axis)
    u /= np.linalg.norm(u, axis=1)[:, None]
    return float(np.arccos(np.clip(u[0] @ u[1], -1.0, 1.0)))


@pytest.mark.parametrize("plant", PLANTS)
def test_the_ur5_slides_up_the_ball_within_one_percent(plant) -> None:
    """examples/ur5_sphere_wrist.toml, 1.5 s at 1 kHz, the library's defaults, both plants.

    The normal turns 0.32 rad (19 deg, the path's ramp first): measured along the start's
    normal the true force would climb to 10 / cos(19 deg) = 10.6 N. Along the local normal the measurement is
    the plant's own contact force (1e-3 N after the touch-down's first 0.2 s, the tool's
    inertial wrench from a backward-differenced acceleration), and the true force's RMS
    after ``settle`` is within 1 % of Fd.
    """
    traj = run_scenario(load_scenario(SPHERE, [f"simulation.plant='{plant}'"]), duration=1.5)
    m = compute_metrics(traj)
    assert _normal_turn(traj, np.array([0.45, 0.0, 0.2])) > 0.3
    assert m["status"] == "ok", m["reason"]
    settled = traj.t >= traj.meta["window_start"]
    error = traj.force[settled, 0] - traj.force_desired[settled, 0]
    assert np.sqrt(np.mean(error**2)) < 0.01 * 10.0 and m["force_peak"] < 10.2
    after = traj.t >= 0.2
    assert np.abs(traj.force_measured[after] - traj.force[after]).max() < 1e-3


@pytest.mark.parametrize("plant", PLANTS)
def test_sliding_round_the_pipe_the_wrist_reads_the_true_force(plant) -> None:
    """The ur5's helix on the pipe with the 0.8 kg tool, 0.8 s: the normal turns 0.3 rad.

    Along the start's normal the true force would end at 10 / cos(0.3) = 10.5 N; along
    the local one the measurement is the true force within 1e-3 N after the touch-down.
    """
    sets = [*UR5_SENSOR, f"simulation.plant='{plant}'"]
    traj = run_scenario(load_scenario(PIPE, sets), duration=0.8)
    assert traj.meta["status"] == "ok", traj.meta["reason"]
    turn = _normal_turn(traj, np.array([0.45, 0.0, 0.2]), np.array([0.0, 1.0, 0.0]))
    assert turn > 0.25
    after = traj.t >= 0.2
    assert traj.force[after, 0].min() > 9.0
    assert np.abs(traj.force_measured[after] - traj.force[after]).max() < 1e-3


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("compensator", ["nn", "nominal-nn"])
def test_the_arm_is_held_from_the_start_with_its_tool(plant, compensator) -> None:
    """The first command is the torque that holds the arm with the tool (1e-9 N m).

    Against Pinocchio's gravity of the ur5 carrying the 0.8 kg tool, built here; MuJoCo
    holds still under it (its acceleration at rest below 1e-6 rad/s^2); the network starts
    where it does without the tool (nominal-nn: at zero; the nominal model carries the
    declared tool too), not at the tool's load.
    """
    sets = [f"simulation.plant='{plant}'", f"controller.compensator='{compensator}'"]
    with_tool = load_scenario(TILTED, [*UR5_SENSOR, *sets])
    built = build_scenario(with_tool, 0.01)
    traj = run_scenario(with_tool, duration=0.003, built=built)
    arm = erd_arm("ur5", "pose")
    q0, rest = built.q0, np.zeros(arm.nv)
    carrying = arm.copy(payload=WristMount(arm, "wrist_3_link", tool=UR5_TOOL).payload())
    holding = carrying.terms(q0, rest).G
    assert np.abs(holding - arm.terms(q0, rest).G).max() > 1.0  # the tool's load is felt
    np.testing.assert_allclose(traj.tau[0], holding, atol=1e-9)
    contact = built.plant.contact(q0, 0.0, rest)
    still = built.plant.acceleration(q0, rest, traj.tau[0], 0.0, contact)
    assert np.abs(still).max() < 1e-6  # 0.4 rad/s^2 with the com placed twice as far
    bare = build_scenario(load_scenario(TILTED, ["sensor.type='wrist'", *sets]), 0.01).hybrid
    assert bare.network is not None
    w0, w0_bare = traj.diagnostics["weight_norm_W"][0], np.linalg.norm(bare.network.W)
    assert w0 == pytest.approx(w0_bare, rel=0.05, abs=1e-9)


def test_the_compiled_loop_never_steps_past_a_wrist_sensor(lib) -> None:
    """With the core built, `simulate` runs a wrist sensor's periods in Python.

    The compiled loop feeds the law the plant's true force: it would bring the true force
    to Fd, 10 N. In Python the law gets the raw reading (the true force less the 1 kg
    tool's 9.81 N and the 2 N offset taken for contact), brings that reading to Fd and so
    presses Fd + 11.8 N.
    """
    off = [*SENSOR, "sensor.compensate=false", "sensor.zero=false"]
    built = build_scenario(load_scenario(CIRCLE, off), 0.5)
    traj = simulate(built.plant, built.controller, 0.5, built.q0, mode="sampled")
    assert traj.meta["loop"] == "python"
    assert traj.force_measured[-1, 0] == pytest.approx(10.0, abs=0.5)  # the reading at Fd
    assert traj.force[-1, 0] == pytest.approx(10.0 + 9.81 + 2.0, abs=0.5)  # what it presses
