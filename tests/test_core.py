"""The compiled core against the Python path: the same plant step, and the GIL left free."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import counted_while

from hybridnn import core
from hybridnn.scenarios.build import build_scenario, load_scenario

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: Planes, friction, a redundant arm, two planes, a finite surface and its step-away fault.
CASES = [
    ("panda_table_circle", []),
    ("panda_table_circle", ["surface.friction=0.3", "joints.damping=0.5", "joints.friction=0.2"]),
    ("ur5_tilted_plane", ["joints.armature=0.05"]),
    ("three_link_corner", ["surface.friction=0.2"]),
    (
        "paper_wall_defaults",
        [
            "faults.surface_half_size=0.05",
            "faults.step_time=0.05",
            "faults.step_duration=1.0",
            "faults.step_distance=0.0005",
        ],
    ),
]


def _plant_and_state(name: str, sets: list[str]):  # type: ignore[no-untyped-def]
    built = build_scenario(load_scenario(EXAMPLES / f"{name}.toml", sets), 0.1)
    rng = np.random.default_rng(7)
    plant = built.plant
    J = plant.contact(built.q0, 0.0).jacobian
    into = plant.surface.normals.sum(axis=0)  # 1 mm into every plane: in contact
    q = built.q0 + np.linalg.pinv(J) @ (1e-3 * into)
    return plant, q, 0.3 * rng.standard_normal(plant.nv), 5.0 * rng.standard_normal(plant.nv)


@pytest.mark.parametrize(("name", "sets"), CASES)
def test_the_compiled_step_is_the_python_step(lib, name: str, sets: list[str], monkeypatch) -> None:
    """One RK4 step and 200 chained ones: the core gives the Python path's numbers (1e-12)."""
    plant, q, v, tau = _plant_and_state(name, sets)
    assert plant.contact(q, 0.0, v).force.min() > 0.0  # every plane pressed
    compiled = plant.compiled()
    assert compiled is not None
    monkeypatch.setattr(plant, "compiled", lambda: None)  # the Python path
    for steps in (1, 200):
        qa, va, qb, vb = q, v, q, v
        for k in range(steps):
            t = k * 1e-3
            shift = plant.faults.surface_offset
            qa, va = compiled.step(
                qa, va, tau, 1e-3, np.array([shift(t), shift(t + 5e-4), shift(t + 1e-3)])
            )
            qb, vb = plant.step(qb, vb, tau, t, 1e-3)
        np.testing.assert_allclose(qa, qb, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(va, vb, rtol=1e-12, atol=1e-12)


def test_the_compiled_step_leaves_the_gil_free(lib) -> None:
    """Two threads stepping two plants together: the core runs while the other holds no GIL.

    Measured as the calls made in the same time, without a clock: one thread's loop in C++
    while the other counts in Python; with the GIL held the counter could not advance.
    """
    plant, q, v, tau = _plant_and_state("panda_table_circle", [])
    compiled = plant.compiled()
    assert compiled is not None
    offsets = np.zeros(3)

    def steps() -> None:
        for _ in range(2000):
            compiled.step(q, v, tau, 1e-3, offsets)

    assert counted_while(steps) > 1000  # the other thread ran while the core stepped


def test_without_the_core_the_python_path_runs_and_says_so(capsys, monkeypatch) -> None:
    """``HYBRIDNN_CORE=0``: no core; a fresh plant or controller runs Python's (said once)."""
    monkeypatch.setenv("HYBRIDNN_CORE", "0")
    assert core.load() is None
    plant, q, v, tau = _plant_and_state("ur5_tilted_plane", [])
    assert plant.compiled() is None
    assert "compiled core" not in capsys.readouterr().err  # chosen: nothing to say
    monkeypatch.setenv("HYBRIDNN_CORE", "1")
    monkeypatch.setattr(core, "_extension", lambda: None)  # an install without the core
    monkeypatch.setattr(core, "_lib", None)
    monkeypatch.setattr(core, "_tried", False)
    monkeypatch.setattr(core, "_told", False)
    fresh, *_ = _plant_and_state("ur5_tilted_plane", [])
    fresh.step(q, v, tau, 0.0, 1e-3)
    fresh.step(q, v, tau, 0.0, 1e-3)
    build_scenario(load_scenario(EXAMPLES / "paper_wall_defaults.toml", []), 0.1)  # a controller
    err = capsys.readouterr().err
    assert err.count("the compiled core is not built") == 1 and "pip install" in err
    assert err.count("\n") == 1  # one line, once per process


def test_a_core_built_against_another_pinocchio_is_refused(lib, capsys, monkeypatch) -> None:
    """A Pinocchio at run time other than the core's: refused in one line, Python's path."""
    built = lib.PINOCCHIO_VERSION
    monkeypatch.setattr(core, "pinocchio_version", lambda: "0.0.1")
    monkeypatch.setattr(core, "_lib", None)
    monkeypatch.setattr(core, "_tried", False)
    monkeypatch.setattr(core, "_told", False)
    assert core.load() is None
    plant, *_ = _plant_and_state("ur5_tilted_plane", [])
    assert plant.compiled() is None
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"built against Pinocchio {built}, this is 0.0.1" in err
    assert "the step runs in Python" in err


def test_importing_the_library_says_nothing_of_the_core() -> None:
    """The notice comes from a plant or controller that could use the core, never on import."""
    import subprocess
    import sys

    code = "import hybridnn, hybridnn.core, hybridnn.simulation.plant, hybridnn.control.hybrid"
    for on in ("0", "1"):
        env = {**__import__("os").environ, "HYBRIDNN_CORE": on}
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
        assert done.returncode == 0 and "core" not in done.stderr, done.stderr


def test_a_rebuild_that_fails_keeps_the_last_build(lib, capsys, monkeypatch) -> None:
    """An editable install's rebuild on import that fails: one line, the last build loads."""
    import importlib.util

    def failing(name: str, *args: object) -> None:
        raise RuntimeError("cmake --build failed")

    monkeypatch.setattr(importlib.util, "find_spec", failing)
    monkeypatch.setattr(core, "_lib", None)
    monkeypatch.setattr(core, "_tried", False)
    monkeypatch.setattr(core, "_told", False)
    assert core.load() is lib  # the module already imported: the last build
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "could not be rebuilt (RuntimeError)" in err


def test_the_compile_command_no_longer_builds_a_core(capsys) -> None:
    """``hybridnn compile --core`` is gone: the core is built at install."""
    from hybridnn.cli.main import main

    assert main(["compile", "--core"]) == 2
    assert "unrecognized arguments: --core" in capsys.readouterr().err


def test_a_sampled_run_is_the_same_with_the_core_and_without(lib, monkeypatch) -> None:
    """The panda's circle, 0.3 s at 1 kHz through ``run_scenario``: the same trajectory."""
    from hybridnn.scenarios.build import run_scenario

    runs = {}
    for on in ("0", "1"):
        monkeypatch.setenv("HYBRIDNN_CORE", on)
        scenario = load_scenario(EXAMPLES / "panda_table_circle.toml", ["surface.friction=0.2"])
        runs[on] = run_scenario(scenario, duration=0.3)
    for name in ("q", "v", "tau", "force"):
        b = getattr(runs["0"], name)
        # 300 periods' rounding, C++ against NumPy: 1e-12 of the scale with the newest
        # releases, 4.4e-12 N m seen with the lowest versions allowed
        np.testing.assert_allclose(
            getattr(runs["1"], name), b, rtol=1e-12, atol=1e-10 * max(np.abs(b).max(), 1.0)
        )


def test_a_loop_in_cpp_steps_as_the_calls_do(lib) -> None:
    """``CorePlant.run``: the chained steps' final state (bit-equal), each step timed."""
    plant, q, v, tau = _plant_and_state("ur5_tilted_plane", [])
    compiled = plant.compiled()
    assert compiled is not None
    qa, va, times = compiled.run(q, v, tau, 1e-3, 300)
    qb, vb = q, v
    for _ in range(300):
        qb, vb = compiled.step(qb, vb, tau, 1e-3, np.zeros(3))
    np.testing.assert_array_equal(qa, qb)
    np.testing.assert_array_equal(va, vb)
    assert times.shape == (300,) and np.all(np.isfinite(times)) and times.min() > 0.0
