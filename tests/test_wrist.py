"""A wrist force/torque sensor: what it reads, what the controller takes from it, runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import erd_arm

from hybridnn import ConfigurationError, RobotModel, ScenarioError
from hybridnn.control.wrist import WristCompensation
from hybridnn.model.tool import identify_tool, tool_wrench
from hybridnn.model.wrist import Tool, WristMount
from hybridnn.scenarios.build import build_scenario, load_scenario, run_scenario
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.wrist_sensor import WristChannel, WristSignal

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
CIRCLE = EXAMPLES / "panda_table_circle.toml"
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
    assert off["status"] == "off-target" and off["force_error_rms"] > 5.0  # lifted off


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
