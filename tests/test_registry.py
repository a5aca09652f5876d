"""A controller and a plant registered from outside the package run from a TOML file."""

from __future__ import annotations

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
from hybridnn.scenarios.registry import CONTROLLERS, PLANTS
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
        register_controller("impedance", ComputedTorque)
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
