"""Monte-Carlo sweeps: seeded, written as they finish, resumable, any executor."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from hybridnn import ConfigurationError
from hybridnn.studies.sweep import Perturbation, sweep
from hybridnn.studies.sweep_summary import summarize

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "three_link_wall.toml"


def test_perturbation_parse_and_draw() -> None:
    """--perturb text parses; draws are seeded and inside their ranges."""
    p = Perturbation.parse("mass=0.3,stiffness=2,noise=0.5,start=0.005")
    assert p == Perturbation(0.3, 2.0, 0.5, 0.005)
    a, b = p.draw(7), p.draw(7)
    assert a == b
    draws = [p.draw(s) for s in range(200)]
    assert all(0.7 <= d["mass_scale"] <= 1.3 for d in draws)
    assert all(0.5 <= d["stiffness_scale"] <= 2.0 for d in draws)
    assert all(0.0 <= d["start_offset"] <= 0.005 for d in draws)
    with pytest.raises(ConfigurationError, match="expected NAME=VALUE with NAME one of mass"):
        Perturbation.parse("weight=3")
    with pytest.raises(ConfigurationError, match="mass must be in"):
        Perturbation.parse("mass=1.5")


def test_sweep_writes_and_resumes(tmp_path) -> None:
    """Runs land in runs.jsonl as they finish; a second call only runs the missing seeds."""
    pert = Perturbation(mass=0.2, noise=0.1)
    args = dict(overrides=["controller.compensator='nominal-nn'"], duration=0.3, progress=False)
    first = sweep(EXAMPLE, 2, pert, tmp_path, executor=ThreadPoolExecutor(2), **args)
    assert first["runs"] == 2 and first["bounded"] == 2
    lines = (tmp_path / "runs.jsonl").read_text().splitlines()
    assert len(lines) == 2
    second = sweep(EXAMPLE, 4, pert, tmp_path, workers=2, **args)
    lines = (tmp_path / "runs.jsonl").read_text().splitlines()
    assert len(lines) == 4  # seeds 0 and 1 were not run again
    assert sorted(json.loads(x)["seed"] for x in lines) == [0, 1, 2, 3]
    assert second["runs"] == 4 and second["bounded_fraction"] == 1.0
    assert (tmp_path / "sweep.png").stat().st_size > 10_000
    assert "bounded: 4 (100.0 %)" in (tmp_path / "summary.md").read_text()


def test_cut_line_is_redone(tmp_path) -> None:
    """A half-written last line (an interrupted sweep) is ignored and its run redone."""
    pert = Perturbation()
    args = dict(duration=0.2, progress=False, executor=ThreadPoolExecutor(1))
    sweep(EXAMPLE, 1, pert, tmp_path, **args)
    with (tmp_path / "runs.jsonl").open("a") as fh:
        fh.write('{"seed": 1, "stat')
    summary = sweep(EXAMPLE, 2, pert, tmp_path, **args)
    assert summary["runs"] == 2 and summary["bounded"] == 2


def test_summary_counts_failures() -> None:
    """Failed runs count as unbounded, and runs beyond the tolerance as not reached."""
    rows = [
        {
            "seed": 0,
            "status": "ok",
            "force_error_rms": 0.05,
            "position_error_rms": 1e-4,
            "torque_peak": 10.0,
            "force_desired_mean": 10.0,
        },
        {
            "seed": 1,
            "status": "ok",
            "force_error_rms": 0.5,
            "position_error_rms": 1e-4,
            "torque_peak": 10.0,
            "force_desired_mean": 10.0,
        },
        {"seed": 2, "status": "failed", "reason": "torque"},
    ]
    s = summarize(rows, tolerance=0.01)
    assert s["bounded"] == 2 and s["within_tolerance"] == 1
    assert s["failures"] == [{"seed": 2, "reason": "torque"}]


def test_bad_sweep_settings(tmp_path) -> None:
    """Zero runs and a bad scenario are refused before any run starts."""
    with pytest.raises(ConfigurationError, match="runs and workers must be >= 1"):
        sweep(EXAMPLE, 0, Perturbation(), tmp_path)
    from hybridnn import ScenarioError

    bad = tmp_path / "bad.toml"
    bad.write_text("duration = 1\n")
    with pytest.raises(ScenarioError):
        sweep(bad, 2, Perturbation(), tmp_path / "o")
