"""The first touch and the task's limits: peaks, bounds, refusals before simulating, exits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hybridnn import HybridController, InfeasibleTaskError, Network, ScenarioError
from hybridnn.cli.main import main
from hybridnn.control.references import Line, constant
from hybridnn.model.arms import two_link_planar
from hybridnn.model.surface import PlaneSurface
from hybridnn.scenarios.build import build_scenario, load_scenario, run_scenario
from hybridnn.simulation.metrics import compute_metrics

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PANDA = EXAMPLES / "panda_table_circle.toml"


def _panda(sets: list[str], duration: float = 1.0) -> dict:
    return compute_metrics(run_scenario(load_scenario(PANDA, sets), duration=duration))


def test_the_network_alone_touches_within_the_bound() -> None:
    """From rest, the network alone on the panda: the peak of the whole run within 1.2 Fd.

    With the paper's start (zero weights) the arm falls onto the table before the network
    knows gravity: 25.7 N for 10 N at 0.055 s, stopped by the default bound of 15 N.
    """
    held = _panda(["controller.compensator='nn'"])
    assert held["status"] == "ok" and held["force_peak_ratio"] <= 1.2
    cold = _panda(["controller.compensator='nn'", "controller.held_torque='none'"])
    assert cold["status"] == "failed" and "beyond its bound 15 N" in cold["reason"]
    assert cold["force_peak_time"] < 0.06


@pytest.mark.parametrize("offset", [0.01, 0.05])
def test_an_approach_from_free_space_touches_within_the_bound(offset: float) -> None:
    """From 1 cm and 5 cm above the table, known model: the impact within 1.5 Fd, settled."""
    m = _panda(["controller.compensator='known'", f"faults.start_offset={offset}"], 2.0)
    assert m["status"] == "ok" and m["force_peak_ratio"] <= 1.5
    assert m["settle_time"] is not None and m["settle_time"] < 1.5


def test_metrics_give_the_peak_of_the_whole_run() -> None:
    """Peak, its time, overshoot and settle time come from every sample, the first included."""
    m = _panda(["controller.compensator='nn'", "simulation.max_force='none'",
                "controller.held_torque='none'", "controller.force_integral='none'"])  # fmt: skip
    assert m["force_peak"] == pytest.approx(25.73, abs=0.05)
    assert m["force_peak_time"] == pytest.approx(0.055, abs=2e-3)
    assert m["force_overshoot"] == pytest.approx(m["force_peak_ratio"] - 1.0)
    assert m["settle_time"] is not None and 0.055 < m["settle_time"] < 1.0


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        (["controller.torque_limit=0.5"], r"joint 'panda_joint4' needs 17.7 N m at t = 0.000 s"),
        (
            ["controller.torque_limit=[87, 3, 87, 87, 12, 12, 12]"],
            r"joint 'panda_joint2' needs 3.0\d N m at t = 0.9\d\d s .* effort limit 3 N m",
        ),
        (["motion.radius=0.5"], r"the path leaves the reach of 'panda_hand_tcp': at t = 2\.\d+ s"),
        (
            ["motion.type='line'", "motion.direction=[1, 0, 0]", "motion.speed=0.2"],
            r"the path meets a singularity of 'panda_hand_tcp'|leaves the reach",
        ),
        (  # a ceiling: the arm reaches up to it, not a table it is told to flip
            ["surface.normal=[0, 0, 1]"],
            r"the path leaves the reach of 'panda_hand_tcp': at t = 1\.5\d+ s",
        ),
    ],
)
def test_a_task_the_arm_cannot_do_is_refused_before_simulating(sets, message) -> None:
    """Checked along the whole path: one line naming the cause, before anything runs."""
    with pytest.raises(ScenarioError, match=message) as info:
        build_scenario(load_scenario(PANDA, sets))
    assert "\n" not in str(info.value)


def test_the_cli_refuses_with_exit_2_and_one_line(tmp_path, capsys) -> None:
    """A refused task exits 2 with one 'hybridnn: error:' line and writes nothing."""
    out = tmp_path / "o"
    code = main(
        ["run", str(PANDA), "--set", "controller.torque_limit=0.5", "-q", "--out", str(out)]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("hybridnn: error:")
    assert not (out / "metrics.json").exists()


def test_exit_codes_tell_ok_off_target_and_failed_apart(tmp_path) -> None:
    """0 ok, 3 off target (a 30 % light model with the paper's law), 1 failed (a bound under the run's 20.2 N peak)."""
    wall = str(EXAMPLES / "paper_wall.toml")
    base = ["run", wall, "-q", "--duration", "1.5", "--set", "settle=1.0"]
    assert main([*base, "--out", str(tmp_path / "a")]) == 0
    light = ["--set", "controller.compensator='nominal'", "--set", "controller.mass_scale=0.7"]
    paper = ["--set", "controller.force_integral='none'"]
    assert main([*base, *light, *paper, "--out", str(tmp_path / "b")]) == 3
    bound = ["--set", "simulation.max_force=20.1"]
    assert main([*base, *light, *bound, "--out", str(tmp_path / "c")]) == 1


def test_a_python_path_off_the_surface_is_refused() -> None:
    """A Line whose direction leaves the plane: an InfeasibleTaskError naming the normal."""
    arm = two_link_planar()
    wall = PlaneSurface([0.61, 0.0], [1.0, 0.0], 1e4)
    with pytest.raises(
        InfeasibleTaskError, match=r"leaves the surface: at t = .* along the normal"
    ):
        HybridController(arm, wall, constant(20.0), Line([0.61, 0.0], [0.3, 1.0], 0.1))


def test_the_network_starts_at_the_output_it_is_given() -> None:
    """Network.start_at: the output at any input, kept by reset, through the output gain."""
    net = Network(7, 2, output_gain=np.diag([2.0, 0.5]), init_scale=0.3)
    net.start_at([10.0, -4.0])
    rng = np.random.default_rng(1)
    for _ in range(3):
        np.testing.assert_allclose(net.forward(rng.normal(size=7)).output, [10.0, -4.0])
    net.W = 0.0
    net.reset()
    np.testing.assert_allclose(net.start_output, [10.0, -4.0])


def test_the_force_integral_removes_a_wrong_models_steady_error() -> None:
    """A 30 % light model without a network: off target with the paper's law, on with k_i."""
    wall = EXAMPLES / "paper_wall.toml"
    light = ["controller.compensator='nominal'", "controller.mass_scale=0.7", "settle=1.5"]
    off = compute_metrics(
        run_scenario(
            load_scenario(wall, [*light, "controller.force_integral='none'"]), duration=3.0
        )
    )
    on = compute_metrics(run_scenario(load_scenario(wall, light), duration=3.0))
    assert off["force_error_rms"] > 2.0 and on["force_error_rms"] < 1e-2 * off["force_error_rms"]
    assert on["force_peak_ratio"] < 1.2


def test_an_approach_with_a_model_too_heavy_touches_within_the_bound() -> None:
    """From 5 cm, a model 0.76 kg heavier than the arm: it reaches the table, within 1.5 Fd.

    Its gravity holds the tool up against the approach the touch cap allows; the force
    integral makes up the speed the arm does not follow, in free space as in contact.
    """
    heavy = ["controller.compensator='nominal'", "controller.link_scales={panda_hand=2.0411}"]
    m = _panda([*heavy, "faults.start_offset=0.05", "settle=1.5"], 2.0)
    assert m["status"] == "ok" and m["force_peak_ratio"] <= 1.5
    assert m["settle_time"] is not None and m["settle_time"] < 1.5
