"""The board (benchmarks/board.py): its cells, a tiny cell per controller, the bandwidth, the gains."""

from __future__ import annotations

import importlib.util
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


def _load(name: str):  # type: ignore[no-untyped-def]
    """A benchmark script as a module (they are scripts, not a package)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


board = _load("board")


def test_the_cell_list_is_the_docs() -> None:
    """docs/board.md's table of cells names the board's cells, in its order, each described."""
    page = (ROOT / "docs" / "board.md").read_text()
    section = page.split("## The cells", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| `([^`]+)` \| (.+?) \|$", section, flags=re.M)
    assert [name for name, _ in rows] == list(board.CELLS)
    for name, what in rows:
        assert what.strip() == board.CELLS[name][0]
    nav = (ROOT / "mkdocs.yml").read_text()
    assert "board.md" in nav


@pytest.fixture(autouse=True)
def tuned():  # type: ignore[no-untyped-def]
    """The board's tuned builder, if a test registered it, removed after it.

    The docs' key table lists the registered controllers: nothing of a test may stay behind.
    """
    from hybridnn.scenarios.registry import CONTROLLERS

    yield
    if board.TUNED in CONTROLLERS:
        CONTROLLERS.unregister(board.TUNED)


def test_one_tiny_cell_per_controller_gives_finite_columns() -> None:
    """Each controller on 0.3 s of the base cell (no force bound): every column a number."""
    cell = board.merged(
        board.cell_scenario("base"),
        {"duration": 0.3, "settle": 0.15, "simulation": {"max_force": "none"}},
    )
    gains = board.read_gains()
    for controller in board.CONTROLLERS:
        job = dict(
            controller=controller,
            cell="base",
            frequency=None,
            scenario=cell,
            gains=gains[controller],
        )
        row = board.run_job(job)
        assert row["status"] in ("ok", "off-target"), (controller, row["reason"])
        for column in ("force_rms", "peak_ratio", "position_rms", "effort_used"):
            assert math.isfinite(row[column]), (controller, column, row[column])
        assert 0.0 < row["effort_used"] < 1.0 and row["peak_ratio"] > 0.0
        assert row["settle_time"] is None or 0.0 <= row["settle_time"] <= 0.3


def _first_order(corner: float, frequency: float) -> float:
    """The gain the board measures on a first-order lag of ``corner`` [Hz], simulated."""
    run = board.LEAD_IN + max(board.PERIODS / frequency, 0.5)
    dt = 1e-4
    t = np.arange(0.0, run, dt)
    u = 10.0 + np.sin(2.0 * math.pi * frequency * t)
    y = np.empty_like(u)
    y[0], a = 10.0, 1.0 - math.exp(-2.0 * math.pi * corner * dt)
    for k in range(1, len(t)):
        y[k] = y[k - 1] + a * (u[k - 1] - y[k - 1])
    start = t[-1] - board.PERIODS / frequency
    return abs(board.sine_gain(t, y, frequency, start)) / abs(
        board.sine_gain(t, u, frequency, start)
    )


@pytest.mark.parametrize("corner", [2.0, 6.3, 17.0])
def test_the_bandwidth_of_a_first_order_response(corner: float) -> None:
    """A first-order lag at the board's frequencies: its -3 dB frequency within 5 %."""
    gains = [_first_order(corner, f) for f in board.FREQUENCIES]
    expected = [1.0 / math.sqrt(1.0 + (f / corner) ** 2) for f in board.FREQUENCIES]
    np.testing.assert_allclose(gains, expected, rtol=0.02)  # the measurement itself
    band = board.bandwidth(board.FREQUENCIES, gains)
    assert band["bound"] == "=" and band["hz"] == pytest.approx(corner, rel=0.05)


def test_the_bandwidth_outside_the_frequencies_a_resonance_and_a_stopped_run() -> None:
    """Out of the band at the lowest frequency '<', in it at the highest '>', +3 dB, a stop.

    +3 dB ends the band as -3 dB does; a stopped run ends it at the frequency before.
    """
    fs = (1.0, 3.0, 10.0, 30.0, 60.0)
    assert board.bandwidth(fs, [0.5, 0.3, 0.1, 0.05, 0.01])["bound"] == "<"
    assert board.bandwidth(fs, [1.0, 1.0, 0.99, 0.9, 0.8]) == {"hz": 60.0, "bound": ">", "note": ""}
    peak = board.bandwidth(fs, [1.0, 10 ** (1.5 / 20), 10 ** (7.5 / 20), 0.5, 0.1])
    # +1.5 dB at 3 Hz, +7.5 dB at 10 Hz: +3 dB a quarter of the way, in log frequency
    assert peak["hz"] == pytest.approx(3.0 * (10.0 / 3.0) ** 0.25, rel=1e-9)
    assert peak["note"] == "+7.5 dB at 10 Hz"
    stopped = board.bandwidth(fs, [1.0, 1.0, 1.02, None, None])
    assert stopped["hz"] == 10.0 and "stopped" in stopped["note"]
    assert board.band_text(stopped) == "10"


def test_the_gains_file_is_read_and_used() -> None:
    """Every controller's frozen gains come from board_gains.json, and reach the controller."""
    from hybridnn.scenarios.build import build_scenario
    from hybridnn.scenarios.schema import parse_scenario

    gains = board.read_gains()
    assert set(gains) == set(board.CONTROLLERS)
    work = board.jobs(["raibert-craig", "osc"], ["base"], gains, [3.0])
    assert [j["gains"] for j in work] == [gains["raibert-craig"]] * 2 + [gains["osc"]] * 2
    board.use_gains("raibert-craig", {**gains["raibert-craig"], "kf": 2.5})
    data = board.merged(board.cell_scenario("base"), {"controller": {"type": board.TUNED}})
    built = build_scenario(parse_scenario(data, "board"), 0.1)
    assert built.controller.kf == 2.5
    assert built.controller.ki == gains["raibert-craig"]["ki"]
    scenario = board.merged(board.cell_scenario("base"), board.hybrid_overrides(gains["hybridnn"]))
    hybrid = build_scenario(parse_scenario(scenario, "board"), 0.1).hybrid
    assert hybrid.lam == gains["hybridnn"]["lambda"]
