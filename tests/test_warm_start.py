"""What a network learned is kept: written with its run, a later run starts from it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hybridnn import ScenarioError, load_scenario, run_scenario
from hybridnn.cli.main import main
from hybridnn.exceptions import ConfigurationError, RunFileError
from hybridnn.simulation.metrics import force_error
from hybridnn.simulation.run_folder import read_learned

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
WALL = str(EXAMPLES / "paper_wall_defaults.toml")


@pytest.fixture(scope="module")
def first_run(tmp_path_factory) -> Path:
    """The network alone on the paper's wall for 2 s: its run folder."""
    out = tmp_path_factory.mktemp("cold")
    assert main(["run", WALL, "--duration", "2", "--out", str(out), "-q"]) in (0, 3)
    return out


def test_a_run_with_a_network_writes_its_final_weights(first_run: Path) -> None:
    """``weights.json`` holds the final weights, their shape and the arm's joints."""
    learned = json.loads((first_run / "weights.json").read_text())
    assert learned["joint_names"] == ["joint1", "joint2"]
    assert (learned["n_inputs"], learned["hidden"], learned["n_outputs"]) == (7, 5, 2)
    assert np.asarray(learned["W"]).shape == (6, 2) and np.asarray(learned["V"]).shape == (8, 5)
    assert read_learned(first_run / "trajectory.npz") == learned  # the same, with the run


def test_a_warm_start_begins_where_the_last_run_ended(first_run: Path, tmp_path) -> None:
    """From the weights it learned, the same task starts closer to its force (first 0.3 s)."""
    cold = run_scenario(load_scenario(WALL), duration=0.5)
    out = tmp_path / "warm"
    assert main(["run", WALL, "--duration", "0.5", "--weights", str(first_run)] + [
        "--out", str(out), "-q"
    ]) in (0, 3)  # fmt: skip
    from hybridnn.simulation.trajectory import Trajectory

    warm = Trajectory.load(out / "trajectory.npz")
    first = cold.t < 0.3

    def rms(traj: Trajectory) -> float:
        return float(np.sqrt(np.mean(force_error(traj)[first] ** 2)))

    assert rms(warm) < 0.8 * rms(cold)  # measured: 6.6 N against 9.4 N
    start = read_learned(first_run)
    assert warm.meta["scenario"]["network"]["weights"] == str(first_run.resolve())
    assert start["W"] != read_learned(out)["W"]  # it went on learning from there


def test_weights_of_another_arm_or_shape_are_refused(first_run: Path) -> None:
    """Another arm's weights name the joints; another network's shape names the size."""
    weights = json.dumps(str(first_run))
    three = EXAMPLES / "three_link_wall.toml"
    nn = "controller.compensator='nn'"
    with pytest.raises(ScenarioError, match=r"\[network\] weights = .*learned on an arm with"):
        run_scenario(load_scenario(three, [f"network.weights={weights}", nn]), duration=0.01)
    with pytest.raises(
        ScenarioError, match=r"weights = .*: the compensator 'known' has no network"
    ):
        load_scenario(three, [f"network.weights={weights}", "controller.compensator='known'"])
    with pytest.raises(ScenarioError, match=r"another network: hidden 5 \(this network: 4\)"):
        run_scenario(
            load_scenario(WALL, [f"network.weights={weights}", "network.hidden=4"]), duration=0.01
        )
    with pytest.raises(RunFileError, match="no learned weights at"):
        read_learned(first_run / "nothing")
    with pytest.raises(ConfigurationError, match="learned on an arm with joints"):
        read_learned(first_run, ["a", "b"])
