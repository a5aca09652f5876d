"""The controller and plant interfaces: the simulator drives anything that implements them."""

from __future__ import annotations

import numpy as np
import pytest

from hybridnn import (
    ConfigurationError,
    Contact,
    Controller,
    ControlOutput,
    ImpedanceController,
    Measurement,
    Plant,
    RaibertCraigController,
    ShapeError,
    simulate,
)
from hybridnn.scenarios.paper import build_case
from hybridnn.simulation.metrics import compute_metrics, force_error


class MassOnSpring(Plant):
    """A 1-kg slider pressing a wall at x = 0.1 m of stiffness 1e3 N/m (one joint, p = 1)."""

    nq = nv = p = 1

    def contact(self, q: np.ndarray, t: float, v: np.ndarray | None = None) -> Contact:
        x = float(q[0])
        return Contact(np.array([1e3 * max(x - 0.1, 0.0)]), np.array([x, 0.0, 0.0]))

    def acceleration(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t: float, contact: Contact
    ) -> np.ndarray:
        return tau - contact.force


class ForcePI(Controller):
    """tau = Fd + 20 int(Fd - F) - 60 v: its state is the force-error integral."""

    name = "force-pi"

    def __init__(self, period: float) -> None:
        super().__init__(1, 1, 1, period)
        self.integral = np.zeros(1)

    def reset_state(self) -> None:
        self.integral = np.zeros(1)

    def get_state(self) -> np.ndarray:
        return self.integral.copy()

    def set_state(self, state: np.ndarray) -> None:
        self.integral = np.array(state, dtype=float)

    def evaluate(self, m: Measurement) -> ControlOutput:
        fd = np.array([5.0])
        err = fd - m.force
        tau = fd + 20.0 * self.integral - 60.0 * m.v
        return ControlOutput(
            tau=tau,
            force_desired=fd,
            x=m.q.copy(),
            x_desired=m.q.copy(),
            state_rate=err,
        )


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_own_plant_and_controller(mode: str) -> None:
    """A test's own plant and controller run in both modes and reach the desired 5 N."""
    traj = simulate(MassOnSpring(), ForcePI(1e-3), 3.0, [0.1], dt=1e-3, mode=mode)
    assert traj.meta["status"] == "ok" and traj.meta["compensator"] == "force-pi"
    assert traj.force.shape == (3000, 1)
    assert set(traj.diagnostics) == ({"step_time_us"} if mode == "sampled" else set())
    assert force_error(traj)[-1] < 1e-3
    assert abs(traj.force[400, 0] - 5.0) > 0.01  # it did move from the start


def test_continuous_state_is_integrated_by_rk4() -> None:
    """Continuous mode integrates the controller's state with the plant: the integral of the
    force error converges to the value that holds the force (0 here: tau = Fd, kv v = 0).
    """
    ctrl = ForcePI(1e-3)
    simulate(MassOnSpring(), ctrl, 4.0, [0.1], dt=1e-3, mode="continuous")
    assert abs(ctrl.integral[0]) < 1e-4


@pytest.mark.parametrize("cls", [RaibertCraigController, ImpedanceController])
def test_baselines_in_both_modes(cls: type) -> None:
    """Raibert-Craig and impedance control run through simulate in both modes on the paper's
    arm, press 20 N within 0.5 N RMS over [2, 3] s, and the two modes agree to 1 %.
    """
    rms = {}
    for mode in ("sampled", "continuous"):
        plant, hyb, q0 = build_case("known")
        ctrl = cls(
            plant.robot.copy(), plant.surface, hyb.force_ref, hyb.motion_ref, plant.robot, q0
        )
        traj = simulate(plant, ctrl, 3.0, q0, mode=mode)
        m = compute_metrics(traj, window_start=2.0)
        assert m["status"] == "ok"
        assert set(traj.diagnostics) >= {"condition"} and "r" not in traj.diagnostics
        rms[mode] = m["force_error_rms"]
    assert rms["sampled"] < 0.5
    assert rms["continuous"] == pytest.approx(rms["sampled"], rel=0.01)


def test_outside_rk4_loop_matches_continuous_simulation() -> None:
    """A user's own RK4 loop, integrating the weights through the public state API, gives the
    simulator's continuous run to round-off.
    """
    plant, ctrl, q0 = build_case("nn")
    dt, n = 1e-3, 200
    ref = simulate(plant, ctrl, n * dt, q0, dt=dt, mode="continuous")
    ctrl.reset()
    q, v = q0.copy(), np.zeros(2)

    def f(t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = plant.contact(q, t)
        out = ctrl.evaluate(ctrl.measurement(t, q, v, c.force))
        return plant.acceleration(q, v, out.tau, t, c), out.state_rate

    states = []
    for k in range(n):
        t = k * dt
        states.append(q.copy())
        x0 = ctrl.get_state()
        a1, k1 = f(t, q, v)
        ctrl.set_state(x0 + dt / 2 * k1)
        a2, k2 = f(t + dt / 2, q + dt / 2 * v, v + dt / 2 * a1)
        ctrl.set_state(x0 + dt / 2 * k2)
        a3, k3 = f(t + dt / 2, q + dt / 2 * (v + dt / 2 * a1), v + dt / 2 * a2)
        ctrl.set_state(x0 + dt * k3)
        a4, k4 = f(t + dt, q + dt * (v + dt / 2 * a2), v + dt * a3)
        ctrl.set_state(x0)
        ctrl.advance(k1 + 2 * k2 + 2 * k3 + k4, dt / 6)
        v2, v3, v4 = v + dt / 2 * a1, v + dt / 2 * a2, v + dt * a3
        q = q + dt / 6 * (v + 2 * v2 + 2 * v3 + v4)
        v = v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    np.testing.assert_allclose(states, ref.q, rtol=0, atol=1e-12)
    assert np.linalg.norm(ctrl.get_state()) == pytest.approx(
        np.hypot(ref.diagnostics["weight_norm_W"][-1], ref.diagnostics["weight_norm_V"][-1]),
        rel=1e-9,
    )


def test_interface_refuses_mismatched_sizes_and_bad_measurements() -> None:
    """Simulate refuses a controller of other sizes; measurement() checks shapes and time."""
    plant, _, q0 = build_case("nn")
    with pytest.raises(ConfigurationError, match=r"controller sizes \(nq, nv, p\) = \(1, 1, 1\)"):
        simulate(plant, ForcePI(1e-3), 0.1, q0)
    ctrl = ForcePI(1e-3)
    with pytest.raises(ShapeError, match=r"expected q of shape \(1,\)"):
        ctrl.measurement(0.0, [0.1, 0.2], [0.0], [0.0])
    with pytest.raises(ShapeError, match="time must be finite"):
        ctrl.measurement(float("nan"), [0.1], [0.0], [0.0])
    with pytest.raises(ShapeError, match="expected wrench of shape"):
        ctrl.measurement(0.0, [0.1], [0.0], [0.0], wrench=[1.0, 2.0])


def test_warm_up_changes_nothing() -> None:
    """warm_up steps once and puts the state back: the next updates are a fresh controller's."""
    plant, a, _ = build_case("nn")
    _, b, _ = build_case("nn")
    q0 = plant.robot.reference_configuration
    b.warm_up(q0)
    np.testing.assert_array_equal(a.get_state(), b.get_state())
    for k in range(3):
        args = (k * 1e-3, q0 + 0.01 * k, np.full(2, 0.1 * k), [20.0 - k])
        np.testing.assert_array_equal(a.update(*args).tau, b.update(*args).tau)
    with pytest.raises(ShapeError, match=r"expected q of shape \(2,\)"):
        b.warm_up([0.1, 0.2, 0.3])
