"""Baselines (Raibert-Craig, impedance) behind the paper's interface, and hybridnn compare.

The baselines start and are bounded as the paper's controller is (soft start, touch cap,
torque limits), a stopped run's row says when and why, and compare exits with the status
of the controller under test.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hybridnn.cli.main import main
from hybridnn.control.envelope import Envelope
from hybridnn.control.impedance import ImpedanceController
from hybridnn.control.raibert_craig import RaibertCraigController
from hybridnn.scenarios.build import build_scenario, load_scenario
from hybridnn.simulation.metrics import compute_metrics, force_error
from hybridnn.studies.compare import run_controller, settling_time

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def paper_short():
    # No force bound: both baselines press past 1.5 Fd on first contact (see below).
    sets = ["duration=3.0", "settle=1.5", "simulation.max_force='none'"]
    return load_scenario(EXAMPLES / "paper_wall.toml", sets)


def test_a_stopped_baseline_is_a_result_with_when_and_why(tmp_path, capsys) -> None:
    """On the paper's wall, in the same envelope, the baselines still press past the bound
    (1.5 Fd = 30 N) on first contact: their rows say when and why, with no RMS, and compare
    exits with the controller under test's status (the first named).
    """
    wall = str(EXAMPLES / "paper_wall.toml")
    args = ["compare", wall, "--set", "duration=0.5", "--out", str(tmp_path)]
    assert main(args) == 0  # hybridnn, the default's first, is ok
    rows = {r["controller"]: r for r in json.loads((tmp_path / "compare.json").read_text())}
    assert rows["hybridnn"]["status"] == "ok" and rows["hybridnn"]["under_test"]
    table = capsys.readouterr().out
    for name in ("raibert-craig", "impedance"):
        r = rows[name]
        assert r["status"] == "failed" and not r["under_test"]
        assert 0.0 < r["stopped_at"] < 0.2  # on first contact
        assert "beyond its bound 30 N" in r["reason"]
        assert r["force_error_rms"] is None and r["settling_time"] is None
        line = next(row for row in table.splitlines() if row.startswith(f"| {name} |"))
        assert line.startswith(f"| {name} | failed | - | - |")
        assert f"stopped at t = {r['stopped_at']:.4f} s: contact force" in line
    order = ["--controllers", "raibert-craig,hybridnn", "--out", str(tmp_path / "rc")]
    assert main([*args[:4], *order]) == 1  # Raibert-Craig under test: failed
    assert "hybridnn: raibert-craig failed: t = " in capsys.readouterr().err


def panda_hold(*sets: str):  # type: ignore[no-untyped-def]
    """The panda holding 10 N on its table (the shipped example, its path a hold)."""
    base = ["motion.type='hold'", "duration=0.6", "settle=0.4"]
    return load_scenario(EXAMPLES / "panda_table_circle.toml", [*base, *sets])


def test_baselines_start_as_the_paper_controller_does() -> None:
    """The panda holding 10 N: bare, Raibert-Craig's first command steps and presses past the
    bound (15 N) in 36 ms; in the paper controller's envelope it starts from the held torque,
    stays within 1.1 Fd and is ok.
    """
    scenario = panda_hold()
    built = build_scenario(scenario.replace("controller", type="raibert-craig"))
    rc, hybrid = built.controller, built.hybrid
    assert isinstance(rc, RaibertCraigController)
    F0 = built.plant.contact(built.q0, 0.0).force
    rc.use_envelope(Envelope.of(hybrid))
    np.testing.assert_array_equal(rc.limits.torque_rate_limit, hybrid.limits.torque_rate_limit)
    held = hybrid.limits.held
    assert held is not None
    first = rc.update(0.0, built.q0, np.zeros(rc.nv), F0).tau
    np.testing.assert_allclose(first, held, atol=1e-9)  # no step: the torque that held it
    rc.use_envelope(Envelope())  # the bare law
    assert np.abs(rc.update(0.0, built.q0, np.zeros(rc.nv), F0).tau - held).max() > 1.0

    traj = run_controller(scenario, "raibert-craig")
    m = compute_metrics(traj)
    assert m["status"] == "ok" and m["force_peak"] < 11.0 and m["force_error_rms"] < 0.01

    def bare(_cls, _hybrid):  # type: ignore[no-untyped-def]
        return Envelope()

    from unittest import mock

    with mock.patch.object(Envelope, "of", classmethod(bare)):
        traj = run_controller(scenario, "raibert-craig")
    assert traj.meta["status"] == "failed" and "beyond its bound 15 N" in traj.meta["reason"]
    assert traj.t[-1] < 0.05


@pytest.mark.parametrize("name", ["raibert-craig", "impedance"])
def test_baselines_touch_at_the_touch_speed(name: str) -> None:
    """From 1 cm above the table the baselines touch at the paper controller's touch speed
    (1 cm/s), and Raibert-Craig's integral, wound up on the approach, does not overshoot.
    """
    traj = run_controller(panda_hold("faults.start_offset=0.01", "duration=0.8"), name)
    m = compute_metrics(traj)
    assert m["status"] == "ok" and m["force_peak"] < 11.0, m["reason"]
    k = int(np.argmax(traj.force[:, 0] > 0.0))  # the first touch
    assert traj.t[k] > 0.15  # it flew, braking, for a while
    speed = np.gradient(-traj.position[:, 2], traj.t)  # into the table (normal -z)
    assert speed[k] < 0.011


@pytest.mark.parametrize("name", ["raibert-craig", "impedance"])
def test_baseline_reaches_the_force(paper_short, name: str) -> None:
    """Each baseline presses the desired 20 N within 0.5 N after 2 s on the paper's wall."""
    traj = run_controller(paper_short, name)
    assert traj.meta["status"] == "ok"
    late = traj.t > 2.0
    assert np.abs(traj.force[late, 0] - 20.0).mean() < 0.5


def test_baselines_have_the_controller_interface(paper_short) -> None:
    """A baseline is driven like HybridController: update(t, q, q', F) -> output.tau."""
    b = build_scenario(paper_short)
    h = b.controller
    robot = b.plant.robot
    for cls in (RaibertCraigController, ImpedanceController):
        ctrl = cls(robot.copy(), h.surface, h.force_ref, h.motion_ref, robot, b.q0)
        out = ctrl.update(0.0, b.q0, np.zeros(2), 0.0)
        assert out.tau.shape == (2,) and np.all(np.isfinite(out.tau))


def test_impedance_set_point_gives_the_force() -> None:
    """Holding still, impedance control settles at Fd: its set point accounts for both springs."""
    s = load_scenario(EXAMPLES / "paper_wall.toml", ["duration=3.0", "motion.type='hold'"])
    traj = run_controller(s, "impedance")
    assert force_error(traj)[-1] < 0.05


def test_settling_time() -> None:
    """Settling time is the last exit from the 5 % band; None if it never settles."""
    from hybridnn.scenarios.paper import run_case

    traj = run_case("known", duration=1.0, mode="sampled")
    st = settling_time(traj)
    assert st is not None and 0.0 < st < 0.5
    traj.force[-1, 0] = 0.0
    assert settling_time(traj) is None


def test_cli_compare(tmp_path, capsys) -> None:
    """Hybridnn compare writes the table (md, json) and the figure for the chosen controllers."""
    code = main(
        [
            "compare",
            str(EXAMPLES / "paper_wall.toml"),
            "--out",
            str(tmp_path),
            "--controllers",
            "hybridnn,impedance",
            "--set",
            "duration=1.0",
            "--set",
            "simulation.max_force='none'",
        ]
    )
    assert code == 0
    rows = json.loads((tmp_path / "compare.json").read_text())
    assert [r["controller"] for r in rows] == ["hybridnn", "impedance"]
    assert {
        "force_error_rms",
        "position_error_rms",
        "torque_peak",
        "settling_time",
        "wall_time",
    } <= set(rows[0])
    assert (tmp_path / "compare.png").stat().st_size > 10_000
    assert "| impedance | ok |" in capsys.readouterr().out
    assert main(["compare", str(EXAMPLES / "paper_wall.toml"), "--controllers", "pid"]) == 2
