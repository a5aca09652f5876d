"""Friction, the 6-axis sensor, the MuJoCo plant, the stiffness estimate, the recorder."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hybridnn import Friction, PlaneSurface, Recorder, ScenarioError
from hybridnn.model.arms import two_link_planar
from hybridnn.scenarios.build import build_scenario, load_scenario, run_scenario
from hybridnn.scenarios.paper import build_case, start_configuration
from hybridnn.simulation.faults import ForceSensor
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.mujoco_plant import MujocoPlant
from hybridnn.simulation.plant import PinocchioPlant

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
WALL = EXAMPLES / "paper_wall.toml"


def test_surface_drag_is_coulomb_along_the_slip() -> None:
    """Mu F along the tangential slip when sliding fast, zero normal part, zero at rest."""
    f = Friction(mu=0.3, slip_speed=1e-3)
    n = np.array([1.0, 0.0, 0.0])
    drag = f.surface_drag(20.0, np.array([0.5, 0.2, 0.0]), n)  # 0.2 m/s along y, 0.5 into n
    np.testing.assert_allclose(drag, [0.0, 6.0, 0.0], rtol=1e-4)
    assert np.all(f.surface_drag(20.0, np.zeros(3), n) == 0.0)
    assert np.all(f.surface_drag(0.0, np.array([0.0, 1.0, 0.0]), n) == 0.0)  # no contact
    tau = Friction(joint_damping=(0.5, 0.1), joint_coulomb=(2.0, 0.0)).joint_torque(
        np.array([1.0, -2.0])
    )
    np.testing.assert_allclose(tau, [0.5 + 2.0 * np.tanh(100.0), -0.2])


def test_plant_friction_and_wrench_feedforward() -> None:
    """The plant's wrench holds the drag; adding J^T of the drag to tau cancels it."""
    plant, _, _ = build_case("known")
    rough = PinocchioPlant(plant.robot, plant.surface, friction=Friction(mu=0.3))
    q = start_configuration(0.611, 0.1)  # 1 mm into the wall
    J2 = plant.robot.task_kinematics(q, np.zeros(2))[0]
    v = np.linalg.solve(J2, [0.0, 0.05])  # sliding up the wall at 5 cm/s
    c = rough.contact(q, 0.0, v)
    assert c.force[0] == pytest.approx(10.0)
    np.testing.assert_allclose(c.wrench[:3], [10.0, 3.0, 0.0], rtol=1e-3)  # mu F along +y
    tau = np.array([30.0, -10.0])
    drag = c.wrench[:3] - c.force[0] * plant.surface.normal
    smooth = plant.acceleration(q, v, tau, 0.0, plant.contact(q, 0.0, v))
    assert not np.allclose(rough.acceleration(q, v, tau, 0.0, c), smooth)
    compensated = rough.acceleration(q, v, tau + c.jacobian.T @ drag, 0.0, c)
    np.testing.assert_allclose(compensated, smooth, atol=1e-9)


def test_sensor_bias_noise_delay_and_wrench() -> None:
    """The normal force is n . wrench; the bias is along n; a delay of 2 returns step k - 2."""
    n = np.array([0.0, 0.0, -1.0])
    s = ForceSensor(0.0, 0.5, 0, normal=n, wrench=True, delay=2)
    outs = [s(np.array([f]), np.r_[f * n, 0, 0, 0]) for f in (1.0, 2.0, 3.0, 4.0)]
    assert [o[0][0] for o in outs] == [1.5, 1.5, 1.5, 2.5]
    np.testing.assert_allclose(outs[3][1][:3], 2.5 * n)
    noisy = ForceSensor(0.1, 0.0, 3, normal=n, wrench=True)
    w = np.array([noisy(np.array([5.0]), np.r_[5.0 * n, 0, 0, 0])[1] for _ in range(4000)])
    assert 0.09 < w[:, 0].std() < 0.11 and abs(w[:, 2].mean() + 5.0) < 0.01


def test_mujoco_plant_matches_pinocchio_and_its_contact_is_calibrated() -> None:
    """Free-space dynamics equal to 1e-6; the static contact force is K x depth to 1e-9."""
    robot = two_link_planar()
    far = PlaneSurface([5.0, 0.0], [1.0, 0.0], 1e4)
    mj, pin_plant = MujocoPlant(robot, far), PinocchioPlant(robot, far)
    assert mj.calibration["relative_error"] < 1e-9
    assert mj.calibration["force"] == pytest.approx(20.0, rel=1e-9)
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, v, tau = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2), rng.uniform(-50, 50, 2)
        a_pin = pin_plant.acceleration(q, v, tau, 0.0, pin_plant.contact(q, 0.0, v))
        np.testing.assert_allclose(
            mj.acceleration(q, v, tau, 0.0, mj.contact(q, 0.0)), a_pin, atol=1e-6
        )
        np.testing.assert_allclose(mj.contact(q, 0.0).position, pin_plant.contact(q, 0.0).position)


def test_mujoco_scenario_runs_like_the_built_in_plant() -> None:
    """The paper's wall, known model, 1 kHz, on MuJoCo: the same errors to 2 digits."""
    pin_run = run_scenario(load_scenario(WALL))  # 15 s, errors after 5 s
    mj_run = run_scenario(load_scenario(WALL, ["simulation.plant='mujoco'"]))
    m_pin, m_mj = compute_metrics(pin_run), compute_metrics(mj_run)
    assert mj_run.meta["plant"]["engine"] == "mujoco"
    assert mj_run.meta["plant"]["contact_check"]["relative_error"] < 1e-9
    assert m_mj["status"] == "ok" and m_mj["force_error_rms"] < 1e-5
    assert m_mj["force_error_rms"] == pytest.approx(m_pin["force_error_rms"], rel=0.5)
    assert m_mj["position_error_rms"] == pytest.approx(m_pin["position_error_rms"], rel=0.5)


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
def test_friction_with_a_wrench_sensor_meets_the_mark(plant: str) -> None:
    """Mu = 0.3 on the paper's wall, known model, 1 kHz: <= 1e-2 N and 0.1 mm with the sensor."""
    sets = [f"simulation.plant='{plant}'", "surface.friction=0.3"]  # 15 s, errors after 5 s
    paper = [*sets, "controller.force_integral='none'"]
    normal_only = compute_metrics(run_scenario(load_scenario(WALL, paper), duration=8.0))
    integral = compute_metrics(run_scenario(load_scenario(WALL, sets), duration=8.0))
    wrench_sets = [*sets, "faults.wrench_sensor=true"]
    wrench = compute_metrics(run_scenario(load_scenario(WALL, wrench_sets)))
    assert normal_only["force_error_rms"] > 0.1  # the normal-only law feels the drag ...
    # ... which the default force integral mostly removes, without the sensor
    assert integral["force_error_rms"] < 0.2 * normal_only["force_error_rms"]
    assert wrench["force_error_rms"] <= 1e-2 and wrench["position_error_rms"] <= 1e-4


def test_mujoco_refuses_faults_it_does_not_have() -> None:
    """A surface step on MuJoCo is refused before simulating, naming the plant."""
    with pytest.raises(ScenarioError, match="mujoco plant has an infinite, fixed plane"):
        build_scenario(load_scenario(WALL, ["simulation.plant='mujoco'", "faults.step_time=1.0"]))


def test_joint_friction_and_armature_in_plant_and_model(tmp_path) -> None:
    """Joint friction and armature reach the plant; with in_model, the known model cancels them."""
    sets = [
        "duration=2.0",
        "settle=1.0",
        "joints.damping=2.0",
        "joints.friction=1.0",
        "joints.armature=0.3",
    ]
    unknown = compute_metrics(run_scenario(load_scenario(WALL, sets)))
    known = run_scenario(load_scenario(WALL, [*sets, "joints.in_model=true"]))
    assert known.meta["plant"]["armature"] == [0.3, 0.3]
    assert compute_metrics(known)["force_error_rms"] < 0.1 * unknown["force_error_rms"]


def test_stiffness_estimate_recovers_a_wrong_stiffness() -> None:
    """Stiffness_scale 2 with the varying force: the estimate finds K and the error of known K."""
    path = EXAMPLES / "paper_wall_defaults.toml"
    sets = ["controller.compensator='known'", "force.amplitude=-10", "duration=4", "settle=2"]
    off = ["controller.stiffness_scale=2", "controller.stiffness_estimate=false"]
    wrong = compute_metrics(run_scenario(load_scenario(path, [*sets, *off])))
    est = run_scenario(
        load_scenario(
            path, [*sets, "controller.stiffness_scale=2", "controller.stiffness_estimate=true"]
        )
    )
    right = compute_metrics(run_scenario(load_scenario(path, sets)))
    assert est.diagnostics["stiffness"][-1] == pytest.approx(1e4, rel=1e-3)
    assert compute_metrics(est)["force_error_rms"] < 0.01 * wrong["force_error_rms"]
    assert compute_metrics(est)["force_error_rms"] == pytest.approx(
        right["force_error_rms"], rel=0.1
    )


def test_recorder_writes_the_metrics_of_a_library_run(tmp_path) -> None:
    """A loop of our own through the public API, recorded: the same metrics as simulate's."""
    plant, ctrl, q0 = build_case("known", soft_start=0.2)
    from hybridnn import simulate

    ref = compute_metrics(simulate(plant, ctrl, 1.0, q0, meta={"window_start": 0.5}))
    ctrl.reset()
    rec = Recorder(plant.surface, case="mine", window_start=0.5)
    q, v = q0.copy(), np.zeros(2)
    for k in range(1000):
        t = k * 1e-3
        c = plant.contact(q, t, v)
        out = ctrl.update(t, q, v, c.force)
        rec.record(t, q, v, out, force=c.force, position=c.position)
        q, v = plant.step(q, v, out.tau, t, 1e-3, c)
    m = rec.write(tmp_path / "mine")
    saved = json.loads((tmp_path / "mine" / "metrics.json").read_text())
    assert saved["force_error_rms"] == pytest.approx(ref["force_error_rms"], rel=1e-9)
    assert m["status"] == "ok" and saved["case"] == "mine"


def test_own_loop_mujoco_example_runs(tmp_path) -> None:
    """The documented own-loop example (MuJoCo, no library plant) writes an ok metrics.json."""
    out = tmp_path / "own"
    cmd = [
        sys.executable,
        str(EXAMPLES / "own_loop_mujoco.py"),
        "--duration",
        "1.5",
        "--out",
        str(out),
    ]
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=300)
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "ok" and m["force_error_rms"] < 1e-2
