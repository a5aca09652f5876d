"""Baselines (Raibert-Craig, impedance) behind the paper's interface, and hybridnn compare."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hybridnn.cli.main import main
from hybridnn.control.impedance import ImpedanceController
from hybridnn.control.raibert_craig import RaibertCraigController
from hybridnn.scenarios.build import build_scenario, load_scenario
from hybridnn.simulation.metrics import force_error
from hybridnn.studies.compare import run_controller, settling_time

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def paper_short():
    # No force bound: both baselines press past 1.5 Fd on first contact (see below).
    sets = ["duration=3.0", "settle=1.5", "simulation.max_force='none'"]
    return load_scenario(EXAMPLES / "paper_wall.toml", sets)


def test_only_hybridnn_stays_within_the_default_force_bound() -> None:
    """Under the default bound (1.5 Fd = 30 N) the baselines are stopped on first contact."""
    scenario = load_scenario(EXAMPLES / "paper_wall.toml", ["duration=1.0"])
    assert run_controller(scenario, "hybridnn").meta["status"] == "ok"
    for name in ("raibert-craig", "impedance"):
        traj = run_controller(scenario, name)
        assert traj.meta["status"] == "failed"
        assert "beyond its bound 30 N" in traj.meta["reason"]
        assert traj.t[-1] < 0.2  # on first contact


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
