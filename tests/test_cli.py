"""The command line: reproduce writes metrics, trajectories, figures and a summary."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hybridnn.cli.main import main

METRIC_KEYS = {
    "case",
    "status",
    "duration",
    "force_error_final",
    "force_error_rms",
    "force_error_max",
    "position_error_final",
    "position_error_rms",
    "torque_peak",
    "weight_norm_max",
    "wall_time",
}


def test_reproduce_writes_files(tmp_path, capsys) -> None:
    """Two short cases give metrics.json with every key, trajectories, figures and summary."""
    code = main(
        [
            "reproduce",
            "--case",
            "known",
            "--case",
            "nn",
            "--duration",
            "0.5",
            "--out",
            str(tmp_path),
            "--quiet",
            "--jobs",
            "1",
        ]
    )
    assert code == 0
    for case in ("known", "nn"):
        metrics = json.loads((tmp_path / case / "metrics.json").read_text())
        assert METRIC_KEYS <= set(metrics)
        # half a second is too short for the network to learn: bounded but off target
        expected = "ok" if case == "known" else "off-target"
        assert metrics["case"] == case and metrics["status"] == expected
        assert case == "known" or "force error RMS" in metrics["reason"]
        assert (tmp_path / case / "trajectory.npz").stat().st_size > 1000
    assert metrics["weight_norm_max"] > 0
    for fig in ("fig03_force_known.png", "fig09_force_nn.png", "fig12_joint_velocities_nn.png"):
        assert (tmp_path / fig).stat().st_size > 10_000
    assert "| known | ok |" in (tmp_path / "summary.md").read_text()
    assert "| nn | off-target |" in capsys.readouterr().out


def test_unknown_case_exits_2(tmp_path, capsys) -> None:
    """An unknown case is refused by the parser with the valid choices."""
    assert main(["reproduce", "--case", "bogus", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hybridnn: error: reproduce: argument --case: invalid choice: 'bogus'")
    assert len(err.strip().splitlines()) == 1


def test_run_scenario_writes_files(tmp_path, capsys) -> None:
    """Hybridnn run writes metrics.json, trajectory.npz and the four figures."""
    from pathlib import Path

    example = Path(__file__).resolve().parent.parent / "examples" / "three_link_wall.toml"
    code = main(
        [
            "run",
            str(example),
            "--out",
            str(tmp_path),
            "--duration",
            "0.5",
            "-q",
            "--set",
            "controller.compensator='nn'",
        ]
    )
    assert code == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert METRIC_KEYS <= set(metrics) and metrics["weight_norm_max"] > 0
    for fig in ("force.png", "position.png", "joints.png", "torques.png"):
        assert (tmp_path / fig).stat().st_size > 10_000


def test_run_bad_scenario_is_one_clean_line(tmp_path, capsys) -> None:
    """A bad scenario exits 2 with one 'hybridnn: error:' line and no traceback."""
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = 1\n[robot]\nname = 'pandaa'\nframe = 'x'\n")
    code = main(["run", str(bad), "--out", str(tmp_path / "o"), "-q"])
    err = capsys.readouterr().err
    assert code == 2
    assert "Traceback" not in err
    assert err.startswith("hybridnn: error:")


@pytest.mark.parametrize("arm", ["panda", "ur5", "kinova", "z1", "two_link_planar"])
def test_inspect_prints_the_arm_and_a_scenario_that_builds(tmp_path, capsys, arm: str) -> None:
    """``hybridnn inspect`` lists joints, limits, frames and the tool's pose; its scenario builds."""
    import re

    from hybridnn.scenarios.build import build_scenario, load_scenario

    assert main(["inspect", arm]) == 0
    out = capsys.readouterr().out
    if arm == "panda":
        assert "| panda_joint4 | -3.07 | -0.0698 | 2.17 | 87 |" in out  # the URDF's limits
        assert "gripper joints locked: panda_finger_joint1, panda_finger_joint2" in out
        assert (
            "tool frame 'panda_hand_tcp'" in out
            and "panda_hand_tcp" in out.split("body frames:")[1]
        )
        assert "position [0.307, 0.000, 0.487] m" in out  # example-robot-data's reference
    toml = re.search(r"```toml\n(.*?)```", out, re.S)
    assert toml is not None
    path = tmp_path / "start.toml"
    path.write_text(toml.group(1))
    built = build_scenario(load_scenario(path))  # the task is checked along its path
    assert built.q0.shape == (built.plant.nq,)
    if arm != "two_link_planar":  # placed as a cell is: the tool along the normal, links clear
        import numpy as np

        from hybridnn.model.tool_axis import axis_of

        scenario = load_scenario(path)
        robot = built.hybrid.robot
        normal = np.asarray(scenario.surface.normal, dtype=float)
        assert axis_of(robot.kinematics(built.q0)[1], scenario.robot.tool_axis) @ normal > 1 - 1e-6
        check = built.limits.workpiece
        assert check is not None and check.path is not None and check.path.nearest is not None
        assert check.path.nearest.distance >= 0.0


def test_inspect_refuses_an_unknown_arm_and_frame(capsys) -> None:
    """An unknown arm lists the valid names; an unknown frame lists the arm's frames."""
    assert main(["inspect", "pandax"]) == 2
    assert "unknown example-robot-data robot 'pandax'; valid names: " in capsys.readouterr().err
    assert main(["inspect", "panda", "--frame", "nope"]) == 2
    assert "no frame 'nope' in the model; frames: universe, panda_link0" in capsys.readouterr().err


def test_first_run_says_it_compiles_and_compile_does_it_ahead(tmp_path) -> None:
    """With an empty kernel cache the first run says it compiles; the next one does not."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "MPLBACKEND": "Agg"}
    run = [sys.executable, "-m", "hybridnn.cli.main", "run", "examples/paper_wall.toml"]
    run += ["--duration", "0.01", "-q", "--out", str(tmp_path / "out")]
    root = Path(__file__).resolve().parent.parent
    first = subprocess.run(run, env=env, cwd=root, capture_output=True, text=True, timeout=600)
    assert first.returncode == 3, first.stderr  # ran (off target: 10 ms is no settling)
    assert "compiling the kernels on first use" in first.stderr
    again = subprocess.run(run, env=env, cwd=root, capture_output=True, text=True, timeout=600)
    assert again.returncode == 3 and "compiling the kernels" not in again.stderr
    ahead = subprocess.run(
        [sys.executable, "-m", "hybridnn.cli.main", "compile"],
        env=env,
        cwd=root,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert ahead.returncode == 0 and "compiled the kernels in" in ahead.stdout


#: A plugin whose controller raises: a bug in a user's code, not a refusal or a failed run.
RAISING = """
import hybridnn


class Raising(hybridnn.Controller):
    name = "raising"

    def __init__(self, ctx):
        super().__init__(ctx.robot.nq, ctx.robot.nv, ctx.surface.p, ctx.period)

    def evaluate(self, m):
        raise ZeroDivisionError("the law divided by zero")


hybridnn.register_controller("raising", Raising)
"""


def test_help_lists_every_exit_code(capsys) -> None:
    """``hybridnn --help`` ends with the exit codes, one a line, each of its own meaning."""
    from hybridnn.cli.main import EXIT_CODES

    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    listed = out.split("exit codes:\n")[1].splitlines()
    assert [int(line.split()[0]) for line in listed] == [0, 1, 2, 3, 4, 5, 130]
    assert len(set(EXIT_CODES.values())) == len(EXIT_CODES)
    assert "unexpected error" in listed[5] and "plugin" in listed[4]
    docs = (Path(__file__).resolve().parent.parent / "docs" / "defaults.md").read_text()
    table = docs.split("Every `hybridnn` command exits with one of these codes")[1]
    rows = table.split("\n\n")[1].splitlines()[2:]  # the table's rows, after its header
    documented = [c for row in rows for c in row.split("|")[1].replace(" ", "").split(",")]
    assert [int(c) for c in documented] == [*EXIT_CODES, 143]  # 143: SIGTERM, beside 130


def test_an_unexpected_exception_is_one_line_exit_5_and_a_log(tmp_path) -> None:
    """A run that raises: one line naming the error and where, the traceback in error.log.

    In the output folder when the command has made it (run), else in a temporary file
    (compare makes its folder once every controller has run); -v prints the traceback too.
    """
    import os
    import re
    import subprocess
    import sys
    import tempfile

    (tmp_path / "raising_plugin.py").write_text(RAISING)
    path = os.pathsep.join(filter(None, [str(tmp_path), os.environ.get("PYTHONPATH")]))
    env = {**os.environ, "PYTHONPATH": path, "MPLBACKEND": "Agg"}
    root = Path(__file__).resolve().parent.parent
    scenario = str(root / "examples" / "paper_wall.toml")
    plugin = ["--plugin", "raising_plugin", "--duration", "0.1"]

    def cli(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "hybridnn.cli", *args],
            env=env,
            cwd=root,
            capture_output=True,
            text=True,
            timeout=600,
        )

    out = tmp_path / "out"
    run = cli(
        "run", scenario, *plugin, "--set", "controller.type='raising'", "-q", "--out", str(out)
    )
    assert run.returncode == 5
    assert "Traceback" not in run.stderr
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith(
        "hybridnn: unexpected error in `run`: ZeroDivisionError: the law divided by zero (at "
    )
    assert f"raising_plugin.py:12, in evaluate); the traceback is in {out}/error.log" in last
    assert last.endswith("(-v prints it)")
    log = (out / "error.log").read_text()
    assert "Traceback (most recent call last)" in log and "ZeroDivisionError" in log
    assert "hybridnn/simulation/loop.py" in log  # the whole traceback, the library's frames too

    cmp_ = cli(
        "-v", "compare", scenario, *plugin, "--controllers", "raising", "--out", str(out / "c")
    )
    assert cmp_.returncode == 5
    assert "Traceback (most recent call last)" in cmp_.stderr  # -v: printed too
    found = re.search(r"the traceback is in (\S+)$", cmp_.stderr.strip().splitlines()[-1])
    assert found is not None, cmp_.stderr
    temp = Path(found.group(1))
    assert temp.parent == Path(tempfile.gettempdir()) and temp.name.startswith("hybridnn-error-")
    assert "ZeroDivisionError" in temp.read_text()
    temp.unlink()
    assert not (out / "c").exists()


def test_compare_help_lists_every_controller_of_the_library(capsys) -> None:
    """``hybridnn compare --help`` names each controller the library registers (the anchors
    too), the continuous row, and the default set.
    """
    import re

    from hybridnn.scenarios.registry import CONTINUOUS, CONTROLLERS, DEFAULT_CONTROLLERS

    assert main(["compare", "--help"]) == 0
    text = re.sub(r"-\s+", "-", " ".join(capsys.readouterr().out.split()))
    assert {"admittance", "fzi-force", "fzi-compliance", "franka-force", "osc"} <= set(
        CONTROLLERS.library
    )
    for name in (*CONTROLLERS.library, CONTINUOUS):
        assert re.search(rf"(?<![\w-]){re.escape(name)}(?![\w-])", text), name
    assert f"(default: {', '.join(DEFAULT_CONTROLLERS)})" in text


def test_inspect_reports_an_arm_whose_gripper_moves_no_mass_and_says_why_no_scenario(
    capsys,
) -> None:
    """bravo7_gripper: its unlocked fingers weigh nothing (the full model is not a RobotModel),
    its report is printed, and where no cell can be made the report says why, exit 0.
    """
    assert main(["inspect", "bravo7_gripper"]) == 0
    out = capsys.readouterr().out
    assert "gripper joints locked:" in out and "bravo_finger1_joint" in out
    assert "```toml" not in out
    assert "no scenario to start from: " in out and "no force is left to press with" in out
