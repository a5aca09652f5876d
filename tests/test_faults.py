"""Faults the controller must survive: contact loss, noise, saturation, model errors."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from hybridnn.cli.main import main
from hybridnn.exceptions import ScenarioError
from hybridnn.scenarios.build import load_scenario, parse_scenario, run_scenario
from hybridnn.simulation.metrics import compute_metrics, force_error

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

BASE = {
    "duration": 4.0,
    "robot": {"urdf": "two_link_planar", "frame": "tool", "task": "planar"},
    "surface": {"point": [0.61, 0.0], "normal": [1.0, 0.0], "stiffness": 1e4},
    "force": {"desired": 20.0},
    "motion": {"type": "line", "start": [0.61, 0.0], "direction": [0.0, 1.0], "speed": 0.05},
    "controller": {"compensator": "known"},  # the derived gains
}


def _run(**sections):
    data = copy.deepcopy(BASE)
    for name, values in sections.items():
        if isinstance(values, dict):
            data.setdefault(name, {}).update(values)
        else:
            data[name] = values
    traj = run_scenario(parse_scenario(data, "test"))
    return traj, compute_metrics(traj, window_start=data.get("settle", 1.0))


STEP_AWAY = {"start_offset": 0.01, "step_time": 2.0, "step_duration": 0.3, "step_distance": 0.003}


def test_free_space_approach_and_surface_step() -> None:
    """From 1 cm off, through a 3 mm step-away of the surface: contact is lost and found again.

    The surface's return at 2.3 s is a 3 mm jump into the tool (30 N more at once), which
    the default force bound (1.5 Fd) stops as a collision reflex would; without the bound
    the loop recovers.
    """
    _, bounded = _run(faults=STEP_AWAY)
    assert bounded["status"] == "failed"
    assert bounded["reason"].startswith("t = 2.3000 s: contact force")
    assert "beyond its bound 30 N" in bounded["reason"]
    traj, m = _run(faults=STEP_AWAY, simulation={"max_force": "none"})
    assert m["status"] != "failed"  # bounded; the lost contact puts it off target
    assert traj.force[0, 0] == 0.0  # free space at the start
    during = (traj.t > 2.0) & (traj.t < 2.3)
    assert np.any(traj.force[during, 0] == 0.0)  # contact lost when the surface stepped away
    assert force_error(traj)[-1] < 1e-3  # settled again after re-contact
    assert m["torque_peak"] < 1000.0


def test_path_leaving_the_edge() -> None:
    """A path that slides off a finite surface loses contact without blowing up."""
    traj, m = _run(duration=3.0, faults={"surface_half_size": 0.1})
    assert m["status"] != "failed"  # bounded; the lost contact puts it off target
    off = traj.position[:, 1] > 0.1 + 1e-3
    assert off.any() and np.all(traj.force[off, 0] == 0.0)
    assert np.abs(traj.tau[off]).max() < 500.0  # off the edge: bounded (start peak excluded)
    # with no force it moves along the normal at lambda Fd / kappa = 0.2 m/s, no faster
    assert np.abs(traj.v[off]).max() < 2.0


def test_noise_bias_and_filter() -> None:
    """Sensor bias shifts the true force by -bias; a 20 Hz filter cuts high-frequency jitter."""
    sim = {"mode": "sampled", "dt": 1e-3}
    raw, m_raw = _run(simulation=sim, faults={"force_noise": 1.0, "force_bias": 0.5})
    filt, m_filt = _run(
        simulation=sim,
        faults={"force_noise": 1.0, "force_bias": 0.5},
        controller={"force_filter": 20.0},
    )
    late = raw.t > 1.0
    offset = float(np.mean(raw.force[late, 0] - raw.force_desired[late, 0]))
    assert offset == pytest.approx(-0.5, abs=0.05)
    jitter_raw = np.std(np.diff(raw.force[late, 0]))
    jitter_filt = np.std(np.diff(filt.force[late, 0]))
    assert jitter_filt < 0.75 * jitter_raw  # step-to-step jitter of the true force
    # the loop (lambda = 100/s) already low-passes the noise: the filter's lag costs a little
    # (the paper's law here: with the force integral the lag costs 10 % more spread)
    no_integral = {"force_filter": 20.0, "force_integral": "none"}
    noise = {"force_noise": 1.0, "force_bias": 0.5}
    raw, _ = _run(simulation=sim, faults=noise, controller={"force_integral": "none"})
    filt, _ = _run(simulation=sim, faults=noise, controller=no_integral)
    spread_raw = np.std(raw.force[late, 0] - raw.force_desired[late, 0])
    spread_filt = np.std(filt.force[late, 0] - filt.force_desired[late, 0])
    assert spread_filt < 1.1 * spread_raw
    assert m_raw["status"] == m_filt["status"] == "ok"


def test_torque_limit_with_network() -> None:
    """Torques saturate at the limit; the network pauses learning there and ends as unlimited."""
    # 125 N m: above the 111 N m the motion needs after 1 s, below the 142 N m transient peak
    # of a network that starts at zero (a held start has no such transient). The cold start
    # held at 125 N m presses 30.7 N at 0.1 s: past the default force bound (1.5 Fd), which
    # stops it; without the bound, the learning under saturation is what is tested.
    cold = {"compensator": "nn", "held_torque": "none"}
    _, bounded = _run(duration=6.0, controller={**cold, "torque_limit": 125.0})
    assert bounded["status"] == "failed" and "beyond its bound 30 N" in bounded["reason"]
    unbounded = {"max_force": "none"}
    traj, m = _run(duration=6.0, controller={**cold, "torque_limit": 125.0}, simulation=unbounded)
    free, m_free = _run(duration=6.0, controller=cold, simulation=unbounded)
    assert m["status"] == "ok"
    assert np.abs(traj.tau).max() <= 125.0 + 1e-9
    assert m_free["torque_peak"] > 135.0  # the limit did bite
    assert m["saturated_fraction"] > 0.01
    assert np.any(np.abs(traj.tau) >= 125.0 - 1e-9)
    assert m["weight_norm_max"] < 1.1 * m_free["weight_norm_max"]  # no wind-up
    assert force_error(traj)[-1] == pytest.approx(force_error(free)[-1], rel=0.05)


def test_path_beyond_the_reach_is_refused() -> None:
    """A line that runs out of the workspace is refused before simulating, naming the point."""
    with pytest.raises(ScenarioError, match=r"leaves the reach of 'tool': at t = 6\.\d+ s"):
        _run(
            duration=7.0,
            motion={"type": "line", "start": [0.61, 0.3], "direction": [0.0, 1.0], "speed": 0.05},
        )


def test_path_into_the_singularity_is_refused() -> None:
    """Up to the workspace edge: the effort the motion needs there is refused, named."""
    with pytest.raises(ScenarioError, match=r"joint 'joint1' needs .* N m at t = 6\.\d+ s"):
        _run(
            duration=6.46,
            motion={"type": "line", "start": [0.61, 0.3], "direction": [0.0, 1.0], "speed": 0.05},
        )


def test_payload_added_mid_run() -> None:
    """A 3 kg payload at t = 2 s disturbs the force; the nominal + network controller recovers."""
    ctrl = {"compensator": "nominal-nn"}
    traj, m = _run(
        duration=6.0,
        controller=ctrl,
        faults={"payload_mass": 3.0, "payload_time": 2.0},
    )
    err = force_error(traj)
    before, after = (
        err[(traj.t > 1.5) & (traj.t < 2.0)].max(),
        err[(traj.t > 2.0) & (traj.t < 3)].max(),
    )
    assert after > 10 * before  # the payload was felt
    assert err[-1] < 0.05 and m["status"] == "ok"


def test_stiffness_known_wrong_by_two() -> None:
    """With the controller's stiffness 2x the true one (Assumption 2 broken) it still converges."""
    traj, m = _run(controller={"stiffness_scale": 2.0})
    assert m["status"] == "ok"
    assert force_error(traj)[-1] < 1e-3


@pytest.mark.parametrize("scale", [0.7, 1.3])
def test_mass_error_thirty_percent(scale: float) -> None:
    """Masses 30 % off in the nominal model: model + network stays within 0.05 N."""
    traj, m = _run(controller={"compensator": "nominal-nn", "mass_scale": scale})
    assert m["status"] == "ok" and m["force_error_rms"] < 0.05


def test_divergence_writes_failed_metrics(tmp_path, capsys) -> None:
    """A run beyond its safety limit exits 1 and still writes its trajectory and metrics."""
    from pathlib import Path

    example = Path(__file__).resolve().parent.parent / "examples" / "three_link_wall.toml"
    code = main(
        [
            "run",
            str(example),
            "--out",
            str(tmp_path),
            "-q",
            "--duration",
            "1",
            "--set",
            "simulation.max_torque=20",
        ]
    )
    assert code == 1
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"] == "failed" and "torque" in metrics["reason"]
    assert (tmp_path / "trajectory.npz").is_file()
    assert "run failed" in capsys.readouterr().err


def test_inertia_scaled_output_keeps_sampled_learning_stable() -> None:
    """Panda at 1 kHz, Fw = 1000: the paper's output layer is refused (it does diverge)."""
    from pathlib import Path

    from hybridnn import ScenarioError
    from hybridnn.control.network import Network
    from hybridnn.scenarios.build import build_scenario, load_scenario

    example = Path(__file__).resolve().parent.parent / "examples" / "panda_table_circle.toml"
    sets = [
        "controller.compensator='nominal-nn'",
        "controller.mass_scale=0.7",
        "controller.kd_inertia=50",
        "controller.lambda=50",
        "network.fw=1000",
        "duration=0.5",
    ]
    raw = [*sets, "controller.torque_limit='none'"]  # the learning loop itself, unsaturated
    with pytest.raises(ScenarioError, match=r"\[network\] fw = 1000: .* on joint 'panda_joint\d'"):
        build_scenario(load_scenario(example, [*raw, "network.output_scale='none'"]))
    scaled = load_scenario(example, raw)  # output_scale = "inertia", the default
    assert run_scenario(scaled).meta["status"] == "ok"
    assert np.abs(run_scenario(scaled).tau).max() < 50.0
    # Forced through, the refused setting diverges: the check did not refuse a stable loop.
    built = build_scenario(scaled)
    n = built.controller.network
    assert n is not None
    built.controller.network = Network(n.n_inputs, n.n_outputs, Fw=1000.0, Gv=1.0)
    assert run_scenario(scaled, built=built).meta["status"] == "failed"
    # With the default torque limits (the URDF's efforts) the diverging learner is held
    # within the arm's limits: saturated, bounded, never commanding more.
    limited = load_scenario(example, sets)
    built = build_scenario(limited)
    built.controller.network = Network(n.n_inputs, n.n_outputs, Fw=1000.0, Gv=1.0)
    held = run_scenario(limited, built=built)
    from hybridnn import RobotModel

    effort = RobotModel.from_spec(held.meta["robot"]).effort_limits  # 87 and 12 N m
    assert effort.min() == 12.0
    # it flails, saturated: the forearm reaches the table first and the run is stopped
    # there, named
    reason = held.meta["reason"]
    assert held.meta["status"] == "failed" and "'panda_link5' is" in reason, reason
    assert "inside the table" in reason
    assert np.all(np.abs(held.tau) <= effort * (1 + 1e-9))

    def diverging(extra: list[str]):  # type: ignore[no-untyped-def]
        scenario = load_scenario(example, [*sets, "surface.clearance='none'", *extra])
        built = build_scenario(scenario)
        built.controller.network = Network(n.n_inputs, n.n_outputs, Fw=1000.0, Gv=1.0)
        return run_scenario(scenario, built=built)

    # the links unchecked, it presses past the force bound (1.5 Fd) and is stopped there
    held = diverging([])
    assert held.meta["status"] == "failed" and "beyond its bound 15 N" in held.meta["reason"]
    assert np.all(np.abs(held.tau) <= effort * (1 + 1e-9))
    # neither checked, the loop runs it through to the end, held within the efforts,
    # saturated; the run fails all the same, and so do its metrics: a joint left its range
    held = diverging(["simulation.max_force='none'"])
    assert held.t[-1] == pytest.approx(0.499)  # not stopped
    assert np.all(np.abs(held.tau) <= effort * (1 + 1e-9)) and held.saturated.any()
    assert held.meta["status"] == "failed" and "beyond its limit" in held.meta["reason"]
    metrics = compute_metrics(held)
    assert metrics["status"] == "failed" and metrics["reason"] == held.meta["reason"]


def test_missed_cycles_keep_the_last_torque_and_twenty_in_a_row_stop_the_run() -> None:
    """A dropped command leaves the arm at the last torque; 20 misses in a row fail the run."""
    from hybridnn.simulation.faults import ControlLink, LinkRun

    link = ControlLink(miss_rate=0.2, burst=3, seed=4)
    missed = link.schedule(500)
    assert not missed[0] and 0.2 < missed.mean() < 0.6
    np.testing.assert_array_equal(missed, ControlLink(miss_rate=0.2, burst=3, seed=4).schedule(500))
    run = LinkRun(link, 500)
    sent = [run.send(k, np.array([float(k)])) for k in range(50)]
    for k in range(1, 50):  # a missed cycle applies the torque of the last one that arrived
        assert sent[k][0] == (sent[k - 1][0] if missed[k] else k)
    late = LinkRun(ControlLink(delay=2), 10)
    assert [late.send(k, np.array([float(k)]))[0] for k in range(5)] == [0.0, 0.0, 0.0, 1.0, 2.0]
    assert ControlLink(miss_rate=0.5, burst=25).stop_at(ControlLink(miss_rate=0.5, burst=25)
                                                       .schedule(200)) is not None  # fmt: skip
    wall = EXAMPLES / "paper_wall_defaults.toml"
    traj = run_scenario(load_scenario(wall, ["faults.miss_rate=0.01", "faults.miss_burst=25"]),
                        duration=1.0)  # fmt: skip
    assert traj.meta["status"] == "failed"
    assert "20 control cycles missed in a row" in traj.meta["reason"]
    with pytest.raises(ScenarioError, match=r"\[faults\] miss_rate = 1.5: must be in \[0, 1\)"):
        load_scenario(wall, ["faults.miss_rate=1.5"])
    with pytest.raises(ScenarioError, match=r"command_delay.*need \[simulation\] mode = .sampled"):
        load_scenario(wall, ["faults.command_delay=1", "simulation.mode='continuous'"])


def test_bad_sensor_samples_never_reach_the_torque() -> None:
    """A NaN or a reading at the sensor's range is replaced by the last good one; too many in
    a row stop the run, named.
    """
    from hybridnn.control.interface import Measurement
    from hybridnn.scenarios.paper import build_case

    _, ctrl, q0 = build_case("known")
    ctrl.reset()
    v = np.zeros(2)
    good = ctrl.step(Measurement(0.0, q0, v, np.array([5.0])))
    for bad in (np.array([np.nan]), np.array([np.inf])):
        out = ctrl.step(Measurement(1e-3, q0, v, bad))
        assert np.isfinite(out.tau).all() and out.fault == ""
    nan_wrench = np.r_[np.nan, 0.0, 0.0, 0.0, 0.0, 0.0]  # a 6-axis sensor's NaN
    out = ctrl.step(Measurement(1e-3, q0, v, np.array([5.0]), nan_wrench))
    assert np.isfinite(out.tau).all() and ctrl.guard.rejected == 3
    ctrl.reset()
    first = ctrl.step(Measurement(0.0, q0, v, np.array([5.0])))
    held = ctrl.step(Measurement(1e-3, q0, v, np.array([np.nan])))  # as if 5 N again
    ctrl.reset()
    ctrl.step(Measurement(0.0, q0, v, np.array([5.0])))
    same = ctrl.step(Measurement(1e-3, q0, v, np.array([5.0])))
    np.testing.assert_array_equal(held.tau, same.tau)
    np.testing.assert_array_equal(first.tau, good.tau)
    for _ in range(10):  # MAX_BAD_SAMPLES in a row
        out = ctrl.step(Measurement(2e-3, q0, v, np.array([np.nan])))
    assert "10 bad force samples in a row (NaN)" in out.fault and np.isfinite(out.tau).all()
    wall = EXAMPLES / "paper_wall_defaults.toml"
    few = run_scenario(load_scenario(wall, ["faults.bad_sample_rate=0.05"]), duration=1.0)
    assert few.meta["status"] == "ok" and np.isfinite(few.tau).all()
    assert compute_metrics(few)["force_error_rms"] < 0.2  # 5 % of the samples lost, held
    many = run_scenario(load_scenario(wall, ["faults.bad_sample_rate=0.9"]), duration=1.0)
    assert many.meta["status"] == "failed" and "bad force samples in a row" in many.meta["reason"]
    assert np.isfinite(many.tau).all()
    ranged = run_scenario(load_scenario(wall, ["faults.sensor_range=15"]), duration=1.0)
    assert "at the sensor's range 15 N" in ranged.meta["reason"]  # Fd = 20 N saturates it
