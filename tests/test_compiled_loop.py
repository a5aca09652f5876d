"""The sampled loop in C++ (``simulate``'s compiled path and ``run_compiled``) against Python's.

``simulate`` runs its sampled periods in the compiled core wherever the core takes the plant
and controller (``meta["loop"] == "compiled"``); a callback keeps the Python loop (with the
same compiled evaluation and plant step), the reference here: the two agree to the bit where
the planes' normals are axis-aligned and to 1e-12 otherwise (a dot product's order).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import counted_while

from hybridnn.control.hybrid import HybridController
from hybridnn.control.references import Hold, constant
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import PlaneSurface
from hybridnn.scenarios.build import build_scenario, load_scenario
from hybridnn.simulation.compiled_loop import run_compiled, unsupported
from hybridnn.simulation.faults import Faults
from hybridnn.simulation.limits import SafetyLimits
from hybridnn.simulation.loop import simulate
from hybridnn.simulation.plant import PinocchioPlant

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
ARRAYS = ("t", "q", "v", "x", "x_desired", "position", "force", "force_desired", "tau")
#: The hybrid controller itself: a stiffness estimate (the default against one plane) steps
#: its own way, which the compiled loop leaves to Python's.
FIXED_STIFFNESS = ["controller.stiffness_estimate=false"]

#: Rounding that 1000 periods compound differently in C++ and in NumPy, as a share of an
#: array's largest entry: 1e-12 with the newest releases, 2.5e-11 seen (the near-zero
#: entries of r) with the lowest versions allowed (pin 3.3.1, numpy 2.2).
ROUNDING = 1e-10


def _python_loop(*args: object) -> None:
    """A callback: ``simulate`` keeps its Python loop."""


def _both(name: str, duration: float, limits: SafetyLimits | None = None):  # type: ignore[no-untyped-def]
    built = build_scenario(load_scenario(EXAMPLES / f"{name}.toml", FIXED_STIFFNESS), duration)
    assert unsupported(built.plant, built.controller) == ""
    runs = [
        simulate(built.plant, built.controller, duration, built.q0, limits=limits, callback=cb)
        for cb in (None, _python_loop)
    ]
    assert [r.meta["loop"] for r in runs] == ["compiled", "python"]
    return runs


@pytest.mark.parametrize(
    "name",
    [
        "paper_wall_defaults",
        "three_link_corner",
        "panda_corner",
        "ur5_tilted_plane",
        "xarm7_vertical_wall",
    ],
)
def test_simulate_in_the_core_gives_the_python_loop_numbers(lib, name: str) -> None:
    """Every array and diagnostic of the trajectory, the status: as the Python loop's."""
    fast, slow = _both(name, 1.0)
    assert fast.meta["status"] == slow.meta["status"] == "ok"
    for key in ARRAYS:
        a, b = getattr(fast, key), getattr(slow, key)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=ROUNDING * np.abs(b).max(), err_msg=key)
    np.testing.assert_array_equal(fast.saturated, slow.saturated)
    assert set(fast.diagnostics) == set(slow.diagnostics)
    for key, b in slow.diagnostics.items():
        if key != "step_time_us":  # the controller's time, measured each way
            a = fast.diagnostics[key]
            np.testing.assert_allclose(
                a, b, rtol=1e-12, atol=ROUNDING * np.abs(b).max(), err_msg=key
            )
    assert np.all(fast.diagnostics["step_time_us"] > 0.0)


def test_a_run_stopped_by_a_limit_stops_where_the_python_loop_does(lib) -> None:
    """A contact-force bound the approach breaks: the same step, the same reason."""
    fast, slow = _both("paper_wall_defaults", 1.0, SafetyLimits(max_force=(12.0,)))
    assert fast.meta["status"] == slow.meta["status"] == "failed"
    assert fast.meta["reason"] == slow.meta["reason"]
    assert "contact force" in fast.meta["reason"]
    assert fast.t.size == slow.t.size < 1000
    np.testing.assert_array_equal(fast.q, slow.q)


def test_what_the_core_does_not_compute_keeps_the_python_loop(lib) -> None:
    """Sensor noise, a force filter: ``simulate`` says so in ``meta["loop"]``, named."""
    built = build_scenario(load_scenario(EXAMPLES / "three_link_wall.toml", FIXED_STIFFNESS), 0.1)
    noisy = PinocchioPlant(built.plant.robot, built.plant.surface, faults=Faults(force_noise=0.05))
    assert "plant faults" in unsupported(noisy, built.controller)
    run = simulate(noisy, built.controller, 0.1, built.q0)
    assert run.meta["loop"] == "python" and run.meta["status"] == "ok"


def _bench_arm(name: str, compensator: str = "nominal-nn"):  # type: ignore[no-untyped-def]
    """A benchmark arm just touching its plane, the library's default controller."""
    robot = (
        RobotModel.from_example_robot_data(
            "panda",
            "panda_hand_tcp",
            "pose",
            locked_joints=["panda_finger_joint1", "panda_finger_joint2"],
        )
        if name == "panda"
        else RobotModel.from_example_robot_data("ur5", "tool0", "pose")
    )
    q = (
        robot.reference_configuration
        if name == "panda"
        else np.array([-0.4, -1.5, 1.8, -2.1, -1.4, 1.1])
    )
    x, R, _ = robot.kinematics(q)
    surface = PlaneSurface(x + [0, 0, 0.001], [0, 0, -1.0], 1e4)
    ctrl = HybridController(
        robot.copy(),
        surface,
        constant(10.0),
        Hold(x),
        compensator=compensator,  # type: ignore[arg-type]
        orientation=R,
        rest_posture=q,
        posture_gain=1.0 if name == "panda" else 0.0,
    )
    return PinocchioPlant(robot, surface), ctrl, q


@pytest.mark.parametrize(("name", "compensator"), [("panda", "nominal-nn"), ("ur5", "nn")])
def test_the_compiled_loop_is_simulate(lib, name: str, compensator: str) -> None:
    """``run_compiled``: the trajectory and the learned weights of ``simulate``, to the bit."""
    plant, ctrl, q0 = _bench_arm(name, compensator)
    run = run_compiled(plant, ctrl, 0.5, q0)
    weights = ctrl.get_state()
    reference = simulate(plant, ctrl, 0.5, q0, dt=1e-3)
    assert run.status == "ok" and reference.meta["status"] == "ok"
    assert run.q.shape == (500, plant.nq) and run.step_us.shape == (500,)
    np.testing.assert_array_equal(run.q, reference.q[:500])
    np.testing.assert_array_equal(run.tau, reference.tau[:500])
    np.testing.assert_array_equal(run.force, reference.force[:500])
    np.testing.assert_array_equal(weights, ctrl.get_state())
    assert run.force[-1, 0] == pytest.approx(10.0, abs=0.5)  # pressing at its target


def test_the_compiled_loop_leaves_the_gil_free(lib) -> None:
    """Another thread counts while the loop runs: the loop holds no GIL."""
    plant, ctrl, q0 = _bench_arm("panda")
    runs = []
    assert counted_while(lambda: runs.append(run_compiled(plant, ctrl, 1.0, q0))) > 1000
    assert runs[0].status == "ok"


def test_the_compiled_loop_refuses_what_it_does_not_compute(lib) -> None:
    """A force filter, sensor noise, a period ``dt`` does not divide: refused, named."""
    plant, ctrl, q0 = _bench_arm("ur5")
    with pytest.raises(ConfigurationError, match="does not divide the period"):
        run_compiled(plant, ctrl, 0.1, q0, dt=3e-4)
    with pytest.raises(ConfigurationError, match="shorter than one control period"):
        run_compiled(plant, ctrl, 1e-4, q0)
    noisy = PinocchioPlant(plant.robot, plant.surface, faults=Faults(force_noise=0.1))
    with pytest.raises(ConfigurationError, match="plant faults"):
        run_compiled(noisy, ctrl, 0.1, q0)
    ctrl.core = None
    with pytest.raises(ConfigurationError, match="no compiled core"):
        run_compiled(plant, ctrl, 0.1, q0)


def test_the_compiled_loop_reports_a_joint_beyond_its_limit(lib) -> None:
    """A start beyond a joint's URDF limit: the run says ``failed``, naming the joint."""
    plant, ctrl, q0 = _bench_arm("panda")
    q = q0.copy()
    q[3] = plant.robot.model.upperPositionLimit[3] + 0.05  # panda_joint4's upper limit
    run = run_compiled(plant, ctrl, 0.05, q)
    assert run.status.startswith("failed: panda_joint4 beyond its limit at step 0")
