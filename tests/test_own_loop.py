"""A loop of the user's own is held to what a run is held to: limits, records, the view."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hybridnn import HybridController, Recorder, scenario_task
from hybridnn.cli.main import main
from hybridnn.control.references import ExponentialApproach, constant
from hybridnn.model.arms import two_link_planar
from hybridnn.model.surface import PlaneSurface
from hybridnn.scenarios.build import build_scenario, load_scenario
from hybridnn.scenarios.paper import build_case, start_configuration

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _controller() -> tuple[HybridController, PlaneSurface, np.ndarray]:
    arm = two_link_planar()
    wall = PlaneSurface([0.61, 0.0], [1.0, 0.0], 1e4)
    q0 = start_configuration()
    ctrl = HybridController(
        arm, wall, constant(20.0), ExponentialApproach([0.61, 0], [0.61, 0.5]), rest_posture=q0
    )
    return ctrl, wall, q0


def test_the_controller_takes_a_scenarios_limits() -> None:
    """Defaults as a scenario's: the URDF's efforts saturate, their rate is limited."""
    ctrl, _, _ = _controller()
    np.testing.assert_allclose(ctrl.torque_limit, [1000.0, 1000.0])
    np.testing.assert_allclose(ctrl.torque_rate_limit, 1000.0 / (50 * 1e-3))  # in 50 periods
    assert ctrl.compensator == "nominal-nn" and ctrl.nominal is ctrl.robot


def _own_loop(ctrl: HybridController, rec: Recorder, q0: np.ndarray, steps: int, scale=1.0):
    plant, _, _ = build_case("known")
    q, v = q0.copy(), np.zeros(2)
    position = np.zeros(3)  # one buffer, rewritten each step (as MuJoCo's data.geom_xpos)
    for k in range(steps):
        t = k * 1e-3
        c = plant.contact(q, t, v)
        out = ctrl.update(t, q, v, c.force)
        position[:] = c.position
        rec.record(t, q, v, out, force=c.force, position=position)
        q, v = plant.step(q, v, scale * out.tau, t, 1e-3, c)
    return q


def test_recorder_copies_limits_and_draws(tmp_path) -> None:
    """Positions of each step, the weight norms, the figures, and a view of the output."""
    ctrl, _, q0 = _controller()
    rec = Recorder(ctrl, case="mine")
    _own_loop(ctrl, rec, q0, 300)
    m = rec.write(tmp_path / "mine")
    traj = rec.trajectory()
    assert len(np.unique(traj.position.round(12), axis=0)) > 250  # not the last one 300 times
    assert m["weight_norm_max"] is not None and m["weight_norm_max"] > 0.0
    assert m["effort_used"] is not None and m["force_peak"] > 0.0
    assert traj.meta["max_force"] == [30.0]  # 1.5 x Fd, as a scenario's default
    for name in ("force", "position", "joints", "torques"):
        assert (tmp_path / "mine" / f"{name}.png").stat().st_size > 10_000
    html = tmp_path / "replay.html"
    assert main(["view", str(tmp_path / "mine"), "--html", str(html)]) == 0
    assert html.stat().st_size > 10_000


def test_a_recorded_loop_beyond_the_effort_limits_is_failed(tmp_path) -> None:
    """A loop that sends 573 % of the effort limits is not ok, and says why."""
    ctrl, _, q0 = _controller()
    rec = Recorder(ctrl, case="too_much")
    plant, _, _ = build_case("known")
    q, v = q0.copy(), np.zeros(2)
    for k in range(50):
        t = k * 1e-3
        c = plant.contact(q, t, v)
        out = ctrl.update(t, q, v, c.force)
        out.tau = 5.73 * 1000.0 * np.sign(out.tau)  # the user's loop sends its own torque
        rec.record(t, q, v, out, force=c.force, position=c.position)
        q, v = plant.step(q, v, out.tau, t, 1e-3, c)
    m = rec.write(tmp_path / "too_much", figures=False)
    saved = json.loads((tmp_path / "too_much" / "metrics.json").read_text())
    assert m["status"] == saved["status"] == "failed"
    assert "on joint 'joint1' beyond its effort limit 1000 N m" in m["reason"]
    assert m["effort_used"] == pytest.approx(5.73)


def test_scenario_task_is_the_runs_start() -> None:
    """The public task of a scenario starts where its run starts, on its path."""
    scenario = load_scenario(EXAMPLES / "panda_table_circle.toml")
    task = scenario_task(scenario)
    built = build_scenario(scenario)
    np.testing.assert_allclose(task.q0, built.q0, atol=1e-12)
    np.testing.assert_allclose(task.motion(0.7).value, built.controller.motion_ref(0.7).value)
    np.testing.assert_allclose(task.orientation, built.controller.orientation)
    assert task.surface.planes[0].penetration(task.path_start) == pytest.approx(0.0, abs=1e-12)


def test_step_timing_in_a_run_and_in_an_own_loop(tmp_path) -> None:
    """metrics.json gives the controller's time per step, for a run and a timed own loop."""
    import gc

    from hybridnn import StepTimer, steady_loop
    from hybridnn.simulation.loop import simulate
    from hybridnn.simulation.metrics import compute_metrics

    plant, ctrl, q0 = build_case("known")
    m = compute_metrics(simulate(plant, ctrl, 0.2, q0, mode="sampled"))
    timing = m["step_time"]
    assert timing["steps"] == 200 and 0.0 < timing["p50_us"] <= timing["p99_us"] <= timing["max_us"]
    assert compute_metrics(simulate(plant, ctrl, 0.01, q0, mode="continuous"))["step_time"] is None
    own, _, start = _controller()
    rec, timer = Recorder(own, case="timed"), StepTimer()
    q, v = start.copy(), np.zeros(2)
    assert gc.isenabled()
    with steady_loop():
        assert not gc.isenabled()  # the collector kept out of the loop
        for k in range(50):
            c = plant.contact(q, k * 1e-3, v)
            with timer:
                out = own.update(k * 1e-3, q, v, c.force)
            rec.record(k * 1e-3, q, v, out, force=c.force, step_time=1e-6 * timer.times_us[-1])
            q, v = plant.step(q, v, out.tau, k * 1e-3, 1e-3, c)
    assert gc.isenabled()  # and given back
    written = rec.write(tmp_path / "timed", figures=False)["step_time"]
    assert written["steps"] == 50 and written["max_us"] == pytest.approx(max(timer.times_us))
    assert timer.summary()["over_1000_us"] == sum(t > 1000 for t in timer.times_us)
