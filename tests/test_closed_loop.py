"""The closed loop: convergence, learning, off-wall start, an outside driver, bad settings."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hybridnn import ConfigurationError, ShapeError
from hybridnn.control.hybrid import HybridController
from hybridnn.control.references import constant
from hybridnn.model.surface import PlaneSurface
from hybridnn.scenarios.paper import build_case, run_case, start_configuration
from hybridnn.simulation.loop import SafetyLimits, simulate
from hybridnn.simulation.metrics import compute_metrics, force_error
from hybridnn.simulation.trajectory import Trajectory


def test_known_dynamics_converges() -> None:
    """With the true model, force and position errors decay to tiny values in 4 s."""
    traj = run_case("known", duration=4.0)
    m = compute_metrics(traj, window_start=3.0)
    assert m["status"] == "ok"
    assert m["force_error_rms"] < 1e-6
    assert m["position_error_rms"] < 1e-9


def test_network_removes_incorrect_offset() -> None:
    """The wrong model leaves a steady force offset > 1 N that model + network removes."""
    wrong = compute_metrics(run_case("incorrect", duration=6.0), window_start=5.0)
    fixed = compute_metrics(run_case("nominal-nn", duration=6.0), window_start=5.0)
    assert wrong["force_error_rms"] > 1.0
    assert fixed["force_error_rms"] < 1e-3


def test_start_off_the_wall_makes_contact() -> None:
    """From 1 cm off the wall: no force at first, contact, then the force settles at 20 N."""
    traj = run_case("known", duration=5.0, start_offset=0.01)
    assert traj.force[0, 0] == 0.0
    assert force_error(traj)[-1] < 1e-4
    assert traj.position[0, 0] == pytest.approx(0.60, abs=1e-9)


def test_outside_driver_matches_simulator() -> None:
    """The controller driven from a hand-written loop gives the simulator's sampled run."""
    plant, ctrl, q0 = build_case("nn")
    duration, dt = 0.3, 1e-3
    ref = simulate(plant, ctrl, duration, q0, dt=dt, mode="sampled")
    ctrl.reset()
    robot, surface = plant.robot, plant.surface
    model, data = robot.model, robot.model.createData()
    fid = robot.frame_id

    def accel(q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        F = surface.force(data.oMf[fid].translation)
        return pin.aba(model, data, q, v, tau - J.T @ (surface.normal * F))

    q, v = q0.copy(), np.zeros(2)
    forces, states = [], []
    for k in range(len(ref)):
        pin.framesForwardKinematics(model, data, q)
        F = surface.force(data.oMf[fid].translation)
        forces.append(F)
        states.append(q.copy())
        tau = ctrl.update(k * dt, q, v, F).tau
        k1q, k1v = v, accel(q, v, tau)
        k2q, k2v = v + dt / 2 * k1v, accel(q + dt / 2 * k1q, v + dt / 2 * k1v, tau)
        k3q, k3v = v + dt / 2 * k2v, accel(q + dt / 2 * k2q, v + dt / 2 * k2v, tau)
        k4q, k4v = v + dt * k3v, accel(q + dt * k3q, v + dt * k3v, tau)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        v = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    np.testing.assert_allclose(ref.force[:, 0], forces, atol=1e-9)
    np.testing.assert_allclose(ref.q, states, atol=1e-12)
    assert np.abs(ref.force[-1, 0]) > 1.0  # the run did press on the wall


def test_sampled_and_continuous_agree_for_known_model() -> None:
    """Sampled (1 ms hold) and continuous loops differ < 1 N in the impact, < 1e-3 N after 1.5 s."""
    a = run_case("known", duration=2.0, mode="sampled")
    b = run_case("known", duration=2.0, mode="continuous")
    late = a.t > 1.5
    assert np.abs(a.force - b.force).max() < 1.0
    assert np.abs(a.force[late] - b.force[late]).max() < 1e-3


def test_divergence_is_reported_and_kept() -> None:
    """A run beyond its torque limit stops as failed and keeps the samples up to there."""
    plant, ctrl, q0 = build_case("nn")
    traj = simulate(plant, ctrl, 1.0, q0, limits=SafetyLimits(max_torque=50.0))
    assert traj.meta["status"] == "failed"
    assert "torque" in traj.meta["reason"]
    assert 0 < len(traj) < 1000


def test_trajectory_round_trip(tmp_path) -> None:
    """A trajectory saved to .npz loads back equal, metadata included."""
    traj = run_case("nn", duration=0.05)
    path = traj.save(tmp_path / "run.npz")
    back = Trajectory.load(path)
    np.testing.assert_array_equal(back.force, traj.force)
    np.testing.assert_array_equal(
        back.diagnostics["weight_norm_W"], traj.diagnostics["weight_norm_W"]
    )
    assert set(back.diagnostics) == set(traj.diagnostics) >= {"r", "condition", "weight_norm_V"}
    assert back.meta["case"] == "nn" and back.meta["robot"]["frame"] == "tool"


def test_bad_settings(two_link) -> None:
    """Negative gains, zero stiffness, wrong shapes and unknown names get clear errors."""
    wall = PlaneSurface([0.61, 0], [1, 0], 1e4)
    f, x = constant(20.0), constant(0.0)
    with pytest.raises(ConfigurationError, match="stiffness must be finite and > 0"):
        PlaneSurface([0.61, 0], [1, 0], 0.0)
    with pytest.raises(ConfigurationError, match="normal must be non-zero"):
        PlaneSurface([0.61, 0], [0, 0], 1e4)
    with pytest.raises(ConfigurationError, match="lambda must be finite and > 0"):
        HybridController(two_link, wall, f, x, lam=-1.0)
    with pytest.raises(ConfigurationError, match="kd must be positive definite"):
        HybridController(two_link, wall, f, x, kd=[200.0, -1.0])
    with pytest.raises(ConfigurationError, match="unknown compensator 'magic'"):
        HybridController(two_link, wall, f, x, compensator="magic")  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match="needs a nominal model"):
        HybridController(two_link, wall, f, x, compensator="nominal")
    ctrl = HybridController(two_link, wall, f, x)
    with pytest.raises(ShapeError, match=r"expected force of shape \(1,\)"):
        ctrl.update(0.0, [0.1, 0.2], [0, 0], [1.0, 2.0])
    with pytest.raises(ShapeError, match=r"expected q of shape \(2,\)"):
        ctrl.update(0.0, [0.1], [0, 0], 0.0)
    with pytest.raises(ConfigurationError, match="out of the arm's reach"):
        start_configuration(2.0, 0.0)
