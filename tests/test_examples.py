"""Each example script runs for a short duration and writes what it says."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _run(script: str, *args: str, cwd: Path) -> str:
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_singularity_study(tmp_path) -> None:
    """The singularity study runs 1.5 s and writes its figure and table."""
    out = _run("singularity_study.py", "--duration", "1.5", "--out", str(tmp_path), cwd=tmp_path)
    assert "| condition of J |" in out
    assert (tmp_path / "singularity.png").stat().st_size > 10_000


def test_robust_learning(tmp_path) -> None:
    """The robust-learning comparison runs 0.6 s per variant and writes its table and figure."""
    out = _run(
        "robust_learning.py",
        "--duration",
        "0.6",
        "--mode",
        "sampled",
        "--jobs",
        "1",
        "--out",
        str(tmp_path),
        cwd=tmp_path,
    )
    assert out.count("| ") >= 8  # header, rule and six variants
    assert (tmp_path / "robust_learning.png").stat().st_size > 10_000


def test_any_arm_table(tmp_path) -> None:
    """The any-arm table runs every example 0.3 s and writes table.md."""
    out = _run("any_arm_table.py", "--duration", "0.3", "--out", str(tmp_path), cwd=tmp_path)
    rows = [line for line in out.splitlines() if line.startswith("| ") and "---" not in line]
    # A 30 % light model with no network lets the arm sag into the surface: the default
    # force bound (1.5 Fd) stops it on first contact; every other row stays within it.
    failed = [r for r in rows if "failed" in r]
    assert all("| nominal, masses -30 % | failed: t = 0.0" in r for r in failed)
    assert all("beyond its bound" in r for r in failed)
    assert sum("| known |" in r and "| ok |" in r for r in rows) >= 6
    assert (tmp_path / "table.md").read_text().count("\n") >= 17


@pytest.mark.parametrize("first", ["2"])
def test_tune_baselines(tmp_path, first: str) -> None:
    """The gain search runs the first combinations of each grid for 0.5 s."""
    out = _run("tune_baselines.py", "--duration", "0.5", "--first", first, cwd=tmp_path)
    assert "raibert-craig (omega, zeta, kf, ki)" in out and "impedance (omega, zeta, k)" in out


def test_interrupted_sweep(tmp_path) -> None:
    """A small sweep interrupted twice and resumed accounts for every run exactly once."""
    out = _run("interrupted_sweep.py", "--runs", "40", "--duration", "0.05", "--after", "6",
               "--out", str(tmp_path / "sweep"), cwd=tmp_path)  # fmt: skip
    assert "runs: 40; unique seeds: 40; all of 0..39: True" in out
    assert "| 1 (SIGINT) | 130 |" in out or "| 1 (SIGINT) | 0 |" in out


def test_contact_tables(tmp_path) -> None:
    """The contact tables run (1.2 s each): three tables, the paper's start peaking higher."""
    out = _run("contact_tables.py", "--duration", "1.2", cwd=tmp_path)
    rows = [line for line in out.splitlines() if line.startswith("| ") and "---" not in line]
    assert len(rows) == 3 + 18 + 4 + 10  # three headers and their rows
    nn_rest = [r for r in rows if r.startswith("| nn | rest |")]
    held, paper = (float(r.split("|")[5]) for r in nn_rest)  # peak force [N]
    assert held < 12.0 < 20.0 < paper


def test_wrist_sensor(tmp_path) -> None:
    """The wrist-sensor table: every compensated run ok, every uncompensated one not."""
    out = _run("wrist_sensor.py", "--duration", "1.2", cwd=tmp_path)
    rows = [line for line in out.splitlines() if line.startswith(("| panda", "| ur5"))]
    assert len(rows) == 24  # two arms, two plants, two compensators, three compensations
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert (cells[4] == "ok") == (cells[3] != "off"), row
    assert out.count("mass 1.0000 kg") == 2


def test_curved_surfaces(tmp_path) -> None:
    """The curved-surface table: every run on the built-in plant ok; MuJoCo's height field refused."""
    out = _run("curved_surfaces.py", "--duration", "1.0", cwd=tmp_path)
    rows = [line for line in out.splitlines() if line.startswith(("| panda", "| ur5", "| xarm7"))]
    assert len(rows) == 16
    for r in rows:
        cells = [c.strip() for c in r.strip("|").split("|")]
        refused = cells[4] == "mujoco" and cells[0] == "xarm7"
        assert cells[5].startswith("refused") if refused else cells[5] == "ok", r
