"""A controller and a plant registered from outside the package run from a TOML file.

Also: plugins (``--plugin``, ``HYBRIDNN_PLUGINS``, an installed entry point) bring their
registrations to the command line, and a name that shadows the library's is refused.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from hybridnn import (
    ConfigurationError,
    Controller,
    ControllerContext,
    ControlOutput,
    Measurement,
    PinocchioPlant,
    PlantContext,
    ScenarioError,
    load_scenario,
    register_controller,
    register_plant,
    run_scenario,
)
from hybridnn.cli.main import main
from hybridnn.scenarios.registry import CONTROLLERS, PLANTS, register_surface
from hybridnn.simulation.metrics import compute_metrics

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


class ComputedTorque(Controller):
    """Task-space computed torque along the surface, the desired force fed forward.

    ``tau = M J^-1 (a - J' q') + C q' + G + J^T n F_d`` with
    ``a = P (xd'' + kv (xd' - x') + kp (xd - x)) - kn n (n . x')`` (``P`` the tangent
    projector): a square-Jacobian arm's law, none of the library's.
    """

    name = "computed-torque"

    def __init__(self, ctx: ControllerContext) -> None:
        robot = ctx.robot
        super().__init__(robot.nq, robot.nv, ctx.surface.p, ctx.period)
        self.robot, self.force_ref, self.motion_ref = robot, ctx.force, ctx.motion
        self.n = ctx.surface.task_normals(robot.task)[0]  # (m,)
        self.P = np.eye(self.n.size) - np.outer(self.n, self.n)

    def evaluate(self, m: Measurement) -> ControlOutput:
        terms = self.robot.terms(m.q, m.v)
        fd = self.force_ref(m.t).value
        ref = self.motion_ref(m.t)
        xdot = terms.J @ m.v
        a = self.P @ (ref.accel + 40.0 * (ref.rate - xdot) + 400.0 * (ref.value - terms.x))
        a -= 40.0 * self.n * (self.n @ xdot)
        qdd = np.linalg.solve(terms.J, a - terms.Jdot @ m.v)
        tau = terms.M @ qdd + terms.C @ m.v + terms.G + terms.J.T @ (self.n * fd[0])
        return ControlOutput(tau=tau, force_desired=fd, x=terms.x, x_desired=ref.value)


class CountingPlant(PinocchioPlant):
    """The built-in plant, counting the contact evaluations (a plant of a user's own)."""

    calls = 0

    def contact(self, q, t, v=None):  # type: ignore[no-untyped-def]
        CountingPlant.calls += 1
        return super().contact(q, t, v)


@pytest.fixture
def registered() -> Iterator[None]:
    """The test's controller and plant registered, and removed afterwards."""
    register_controller("computed-torque", ComputedTorque)

    @register_plant("counting")
    def _counting(ctx: PlantContext) -> CountingPlant:
        return CountingPlant(ctx.robot, ctx.surface, ctx.faults, ctx.friction)

    yield
    CONTROLLERS.unregister("computed-torque")
    PLANTS.unregister("counting")


def test_registered_controller_and_plant_run_from_a_file(tmp_path: Path, registered) -> None:
    """Named in a TOML file, they are built by the registry and reach the desired force."""
    path = tmp_path / "own.toml"
    path.write_text(
        "duration = 2.0\nsettle = 1.0\n"
        '[simulation]\nplant = "counting"\nmode = "sampled"\n'
        '[robot]\nurdf = "two_link_planar"\nframe = "tool"\ntask = "planar"\n'
        "[surface]\npoint = [0.61, 0.0]\nnormal = [1.0, 0.0]\nstiffness = 10000.0\n"
        "[force]\ndesired = 20.0\n"
        '[controller]\ntype = "computed-torque"\n'
    )
    CountingPlant.calls = 0
    traj = run_scenario(load_scenario(path))
    m = compute_metrics(traj)
    assert m["status"] == "ok", m["reason"]
    assert traj.meta["compensator"] == "computed-torque"
    assert CountingPlant.calls >= 2000  # every 1 ms step of 2 s went through it
    assert m["force_error_rms"] < 0.05 and m["force_peak"] < 21.0


def test_registered_controller_runs_in_compare(tmp_path: Path, registered, capsys) -> None:
    """``hybridnn compare --controllers`` takes the registered name beside the library's."""
    out = tmp_path / "cmp"
    code = main(
        [
            "compare",
            str(EXAMPLES / "paper_wall.toml"),
            "--controllers",
            "hybridnn,computed-torque",
            "--duration",
            "1.0",
            "--out",
            str(out),
            "--set",
            "settle=0.5",
        ]
    )
    text = capsys.readouterr().out
    assert code in (0, 3), text
    table = (out / "compare.md").read_text()
    assert "| computed-torque |" in table and "| hybridnn |" in table


def test_unknown_and_taken_names_are_refused(tmp_path: Path, registered) -> None:
    """A name not registered is refused with the registered ones; a taken one is not replaced."""
    path = tmp_path / "bad.toml"
    path.write_text(
        (EXAMPLES / "paper_wall.toml")
        .read_text()
        .replace("[controller]", '[controller]\ntype = "pid"')
    )
    with pytest.raises(
        ScenarioError, match=r"\[controller\] type = 'pid': allowed: hybridnn, .*computed-torque"
    ):
        load_scenario(path)
    with pytest.raises(ConfigurationError, match="already registered"):
        register_controller("computed-torque", ComputedTorque)
    with pytest.raises(ConfigurationError, match="not callable"):
        register_plant("broken", 3)  # type: ignore[arg-type]
    empty = tmp_path / "refused"
    assert (
        main(
            [
                "compare",
                str(EXAMPLES / "paper_wall.toml"),
                "--controllers",
                "pid",
                "--out",
                str(empty),
            ]
        )
        == 2
    )
    assert not empty.exists()  # a refusal leaves no empty folder


@pytest.mark.parametrize(
    ("register", "name", "shadows"),
    [
        (register_controller, "impedance", "the library's own controller 'impedance'"),
        (register_controller, "hybridnn", "the library's own controller 'hybridnn'"),
        (register_controller, "hybridnn-continuous", "the row of `hybridnn compare`"),
        (register_plant, "mujoco", "the library's own plant 'mujoco'"),
        (register_surface, "sphere", "the library's own surface 'sphere'"),
    ],
)
def test_a_name_that_shadows_the_librarys_is_refused(register, name: str, shadows: str) -> None:
    """A library name or a compare row is refused, even with replace=True, naming both."""
    for replace in (False, True):
        with pytest.raises(ConfigurationError, match=f"named '{name}' would shadow") as err:
            register(name, ComputedTorque, replace=replace)
        assert shadows in str(err.value)
    assert CONTROLLERS.builder("impedance").__module__ == "hybridnn.scenarios.baselines"
    assert "hybridnn-continuous" not in CONTROLLERS  # a compare row, not a controller
    with pytest.raises(ConfigurationError, match="the library's own: it cannot be removed"):
        CONTROLLERS.unregister("impedance")


#: A plugin of one's own: a controller that is none of the library's (it holds the arm's
#: start with a joint PD on the model's gravity and feeds the desired force forward).
PLUGIN = """
import numpy as np
import hybridnn


class HoldAndPress(hybridnn.Controller):
    name = "my-ctrl"

    def __init__(self, ctx):
        super().__init__(ctx.robot.nq, ctx.robot.nv, ctx.surface.p, ctx.period)
        self.robot, self.force_ref, self.motion_ref = ctx.robot, ctx.force, ctx.motion
        self.q0 = ctx.q0.copy()
        self.n = ctx.surface.task_normals(ctx.robot.task)

    def evaluate(self, m):
        terms = self.robot.terms(m.q, m.v)
        fd = self.force_ref(m.t).value
        tau = terms.G + terms.J.T @ (self.n.T @ fd) - 50.0 * m.v
        return hybridnn.ControlOutput(
            tau=tau, force_desired=fd, x=terms.x, x_desired=self.motion_ref(m.t).value
        )


hybridnn.register_controller("my-ctrl", HoldAndPress)
"""
ROOT = Path(__file__).resolve().parent.parent
#: The paper's arm holding still on its wall: the plugin's law can hold it there.
HOLD = ["--set", "motion.type='hold'", "--duration", "0.5", "--set", "settle=0.25"]


def hybridnn_cli(
    folder: Path, *args: str, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """``hybridnn ARGS`` in a new process with ``folder`` on its PYTHONPATH."""
    path = os.pathsep.join(filter(None, [str(folder), os.environ.get("PYTHONPATH")]))
    full = {**os.environ, "PYTHONPATH": path, "MPLBACKEND": "Agg", **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", "hybridnn.cli", *args],
        env=full,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_plugin_controller_runs_and_compares_from_the_command_line(tmp_path: Path) -> None:
    """``run --plugin`` runs the plugin's controller; ``compare --plugin`` shows its row."""
    from hybridnn.simulation.trajectory import Trajectory

    (tmp_path / "my_module.py").write_text(PLUGIN)
    scenario = str(EXAMPLES / "paper_wall.toml")
    run = hybridnn_cli(
        tmp_path,
        "run",
        scenario,
        "--plugin",
        "my_module",
        "--set",
        "controller.type='my-ctrl'",
        *HOLD,
        "-q",
        "--out",
        str(tmp_path / "run"),
    )
    assert run.returncode == 0, run.stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["force_error_rms"] < 0.5  # of 20 N
    assert Trajectory.load(tmp_path / "run" / "trajectory.npz").meta["compensator"] == "my-ctrl"
    cmp_ = hybridnn_cli(
        tmp_path,
        "compare",
        scenario,
        "--plugin",
        "my_module",
        "--controllers",
        "hybridnn,my-ctrl",
        *HOLD,
        "--out",
        str(tmp_path / "cmp"),
    )
    assert cmp_.returncode == 0, cmp_.stderr
    rows = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert [r["controller"] for r in rows] == ["hybridnn", "my-ctrl"]
    assert rows[1]["status"] == "ok" and rows[1]["force_error_rms"] < 0.5
    assert "| my-ctrl | ok |" in cmp_.stdout
    without = hybridnn_cli(tmp_path, "run", scenario, "--set", "controller.type='my-ctrl'")
    assert without.returncode == 2 and "allowed: hybridnn, raibert-craig" in without.stderr


def test_plugin_that_does_not_load_is_one_line_and_exit_4(tmp_path: Path) -> None:
    """A missing module, and a plugin whose name shadows a compare row: one line, exit 4."""
    (tmp_path / "shadowing.py").write_text(
        "import hybridnn\nhybridnn.register_controller('hybridnn-continuous', lambda ctx: ctx.hybrid)\n"
    )
    scenario = str(EXAMPLES / "paper_wall.toml")
    missing = hybridnn_cli(tmp_path, "run", scenario, "--plugin", "no_such_plugin")
    assert missing.returncode == 4
    assert missing.stderr.strip().splitlines() == [
        "hybridnn: error: --plugin no_such_plugin: no module named 'no_such_plugin' (install "
        "it, or put its folder on PYTHONPATH)"
    ]
    shadow = hybridnn_cli(
        tmp_path, "compare", scenario, "--plugin", "shadowing", "--out", str(tmp_path / "c")
    )
    lines = shadow.stderr.strip().splitlines()
    assert shadow.returncode == 4 and len(lines) == 1, shadow.stderr
    assert lines[0].startswith("hybridnn: error: --plugin shadowing: importing it raised")
    assert (
        "a controller named 'hybridnn-continuous' would shadow the row of `hybridnn compare`"
        in lines[0]
    )
    assert "shadowing.py:2" in lines[0]  # where, in the plugin
    assert not (tmp_path / "c").exists()  # nothing ran


def test_installed_and_environment_plugins_load_once(tmp_path: Path) -> None:
    """An installed package's entry point and HYBRIDNN_PLUGINS load at the first look-up, once.

    No ``--plugin`` is given; a broken installed plugin is one line and exit 4.
    """
    (tmp_path / "my_module.py").write_text(PLUGIN + "\nprint('loaded my_module')\n")
    (tmp_path / "other_module.py").write_text(
        "import hybridnn\nprint('loaded other_module')\n"
        "hybridnn.register_controller('other-ctrl', lambda ctx: ctx.hybrid)\n"
    )
    dist = tmp_path / "my_plugin-1.0.dist-info"  # what pip writes for an installed package
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: my-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[hybridnn.plugins]\nmine = my_module\n")
    code = textwrap.dedent(
        """
        from hybridnn.scenarios.registry import CONTROLLERS, load_plugins
        print(sorted(set(CONTROLLERS) - set(CONTROLLERS.library)))
        print(load_plugins())
        """
    )
    path = os.pathsep.join(filter(None, [str(tmp_path), os.environ.get("PYTHONPATH")]))
    env = {**os.environ, "PYTHONPATH": path, "HYBRIDNN_PLUGINS": "other_module"}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == [
        "loaded other_module",
        "loaded my_module",
        "['my-ctrl', 'other-ctrl']",
        "('other_module', 'mine = my_module')",
    ]
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "my_plugin-1.0.dist-info").mkdir()
    (broken / "my_plugin-1.0.dist-info" / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: my-plugin\nVersion: 1.0\n"
    )
    (broken / "my_plugin-1.0.dist-info" / "entry_points.txt").write_text(
        "[hybridnn.plugins]\nmine = gone_module\n"
    )
    run = hybridnn_cli(broken, "run", str(EXAMPLES / "paper_wall.toml"))
    assert run.returncode == 4
    assert run.stderr.startswith(
        "hybridnn: error: the installed plugin 'mine' of my-plugin (hybridnn.plugins: "
        "gone_module) did not load: ModuleNotFoundError: No module named 'gone_module'"
    )
