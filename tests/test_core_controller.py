"""The compiled controller against the Python path: every compensator, p = 1..3, each task.

The Python functions are the reference; the compiled evaluation
([`hybridnn.core.controller`][]) must give their numbers to 1e-12 relative, step by step and
over a chained run, in sampled and continuous mode.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hybridnn.control.compensators import COMPENSATORS
from hybridnn.control.hybrid import HybridController
from hybridnn.control.interface import Measurement
from hybridnn.control.references import ForceProfiles, Hold, constant
from hybridnn.model.friction import Friction
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import Planes, PlaneSurface
from hybridnn.scenarios.build import build_scenario, load_scenario
from hybridnn.simulation.loop import simulate

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: Each task kind, p = 1 and 2, a redundant arm with a posture, a plant of friction.
SCENARIOS = [
    "paper_wall_defaults",  # the two-link arm, planar, p = 1
    "three_link_corner",  # planar, p = 2, redundant with a posture
    "panda_corner",  # position task, p = 2, redundant
    "panda_table_circle",  # pose task, p = 1, redundant
    "ur5_table_fence",  # pose task, p = 2
]
FIELDS = ("tau", "state_rate", "r", "qr_dot", "qr_ddot", "h_hat", "x")


def _close(a: np.ndarray, b: np.ndarray, what: str) -> None:
    scale = max(float(np.max(np.abs(b), initial=0.0)), 1e-12)
    np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-12 * scale, err_msg=what)


def _same_outputs(ctrl: HybridController, measurements: list[Measurement]) -> int:
    """Each measurement evaluated by the core and by Python, compared; the cut ones counted."""
    compiled, cut = ctrl.core, 0
    assert compiled is not None
    for m in measurements:
        ctrl.core = compiled
        a = ctrl.evaluate(m)
        ctrl.core = None
        b = ctrl.evaluate(m)
        for name in FIELDS:
            _close(getattr(a, name), getattr(b, name), name)
        assert a.saturated == b.saturated
        cut += int(b.saturated)
        for name in ("condition", "damping", "nullspace_error"):
            assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-10, abs=1e-14)
    ctrl.core = compiled
    return cut


def _states(ctrl: HybridController, q0: np.ndarray, rng: np.random.Generator) -> list[Measurement]:
    """Near the start, in contact and off it, with and without a measured wrench."""
    out = []
    for k in range(6):
        q = q0 + 0.05 * rng.standard_normal(q0.size)
        v = 0.4 * rng.standard_normal(ctrl.robot.nv)
        F = np.abs(8.0 * rng.standard_normal(ctrl.surface.p)) * (k % 3 != 0)  # some off
        wrench = rng.standard_normal(6) if k % 2 else None
        out.append(Measurement(0.05 + 0.04 * k, q, v, F, wrench))
    return out


@pytest.mark.parametrize("compensator", COMPENSATORS)
@pytest.mark.parametrize("name", SCENARIOS)
def test_the_compiled_evaluation_is_the_python_one(lib, name: str, compensator: str) -> None:
    """Each scenario and compensator: ``tau``, the weight rates and the references (1e-12).

    Inside the soft start and after it, with the force integral, the touch latch armed, the
    torque-rate limit acting, a measured wrench and none.
    """
    built = build_scenario(
        load_scenario(EXAMPLES / f"{name}.toml", [f"controller.compensator={compensator}"]), 0.5
    )
    ctrl = built.controller
    assert isinstance(ctrl, HybridController) and ctrl.core is not None
    rng = np.random.default_rng(3)
    states = _states(ctrl, built.q0, rng)
    ctrl.reset()
    ctrl.step(states[0])  # the first step: t0 set, the limits' last command recorded
    ctrl.integral.value[:] = 0.01 * rng.standard_normal(ctrl.integral.value.size)
    ctrl.touch.armed[:] = 1.0
    _same_outputs(ctrl, states)  # continuous: no rate limit
    ctrl._rated = True  # noqa: SLF001 - the sampled step's limits, as step() sets them
    try:
        cut = _same_outputs(ctrl, states)
    finally:
        ctrl._rated = False  # noqa: SLF001
    assert cut >= 1  # the random states step the torque beyond its rate limit


def _three_planes() -> tuple[HybridController, np.ndarray]:
    """The panda in a position task pressed into a corner of three planes (p = 3)."""
    robot = RobotModel.from_example_robot_data(
        "panda",
        "panda_hand_tcp",
        "position",
        locked_joints=["panda_finger_joint1", "panda_finger_joint2"],
    )
    q = robot.reference_configuration
    x = robot.kinematics(q)[0]
    normals = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    surface = Planes([PlaneSurface(x - 1e-3 * np.array(n), n, 1e4) for n in normals])
    ctrl = HybridController(
        robot,
        surface,
        ForceProfiles([constant(5.0)] * 3),
        Hold(x),
        compensator="nominal-nn",
        rest_posture=q,
        posture_gain=2.0,
        joint_friction=Friction(joint_damping=(0.1,) * 7, joint_coulomb=(0.2,) * 7),
        torque_limit=50.0,
        check_path=False,
    )
    return ctrl, q


def test_three_planes_and_the_model_joint_friction(lib) -> None:
    """Three planes, a posture in the null space, the model's joint friction: the same."""
    ctrl, q0 = _three_planes()
    assert ctrl.surface.p == 3 and ctrl.core is not None
    ctrl.step(Measurement(0.0, q0, np.zeros(7), np.full(3, 5.0), None))
    _same_outputs(ctrl, _states(ctrl, q0, np.random.default_rng(5)))


def test_a_moving_desired_rotation(lib) -> None:
    """A pose task whose ``Rd`` turns (``t -> (Rd, omega_d, alpha_d)``): the same numbers."""
    built = build_scenario(load_scenario(EXAMPLES / "panda_table_circle.toml", []), 0.5)
    base = built.controller
    R0 = base.orientation
    w = np.array([0.1, -0.2, 0.3])

    def turning(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        import pinocchio as pin

        return pin.exp3(w * t) @ R0, w, np.zeros(3)

    ctrl = HybridController(
        base.robot,
        base.surface,
        base.force_ref,
        base.motion_ref,
        orientation=turning,
        rest_posture=base.rest_posture,
        posture_gain=1.0,
        check_path=False,
    )
    assert ctrl.core is not None and ctrl.orientation_ref is not None
    _same_outputs(ctrl, _states(ctrl, built.q0, np.random.default_rng(9)))


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
@pytest.mark.parametrize("case", ["known", "nn"])
def test_the_paper_cases_run_the_same_with_the_core_and_without(
    lib, case: str, mode: str, monkeypatch
) -> None:
    """The paper's two-link runs, 0.5 s, each mode: the same trajectory to 1e-10."""
    from hybridnn.scenarios.paper import run_case

    runs = {}
    for on in ("1", "0"):
        monkeypatch.setenv("HYBRIDNN_CORE", on)
        runs[on] = run_case(case, duration=0.5, mode=mode)  # type: ignore[arg-type]
        assert runs[on].meta["status"] == "ok"
    for name in ("q", "v", "tau", "force"):
        a, b = getattr(runs["1"], name), getattr(runs["0"], name)
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10 * np.abs(b).max(), err_msg=name)


def test_a_redundant_arm_runs_the_same_with_the_core_and_without(lib, monkeypatch) -> None:
    """The panda's circle (pose task, a posture), 0.3 s sampled: the same trajectory."""
    runs = {}
    for on in ("1", "0"):
        monkeypatch.setenv("HYBRIDNN_CORE", on)
        built = build_scenario(load_scenario(EXAMPLES / "panda_table_circle.toml", []), 0.3)
        assert (built.controller.core is not None) == (on == "1")
        runs[on] = simulate(built.plant, built.controller, 0.3, built.q0, dt=1e-3)
        assert runs[on].meta["status"] == "ok"
    for name in ("q", "v", "tau", "force"):
        a, b = getattr(runs["1"], name), getattr(runs["0"], name)
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10 * np.abs(b).max(), err_msg=name)


def test_a_closed_form_model_keeps_the_python_path(lib) -> None:
    """A nominal model that is not a RobotModel (the two-link closed form): Python's."""
    from hybridnn.model.closed_form import TwoLinkClosedForm

    built = build_scenario(load_scenario(EXAMPLES / "paper_wall_defaults.toml", []), 0.1)
    base = built.controller
    ctrl = HybridController(
        base.robot,
        base.surface,
        base.force_ref,
        base.motion_ref,
        compensator="nominal",
        nominal=TwoLinkClosedForm(),
        check_path=False,
    )
    assert ctrl.core is None


def test_a_setting_changed_afterwards_configures_the_core(lib) -> None:
    """``Kd`` and the posture put in after construction: the core is made from the new settings."""
    built = build_scenario(load_scenario(EXAMPLES / "ur5_tilted_plane.toml", []), 0.5)
    ctrl = built.controller
    m = _states(ctrl, built.q0, np.random.default_rng(2))[1]
    before, first = ctrl.evaluate(m).tau.copy(), ctrl.core
    ctrl.Kd = 2.0 * ctrl.Kd  # a property: configure(Kd=...)
    ctrl.configure(posture_gain=3.0)
    after = ctrl.evaluate(m).tau
    assert ctrl.core is first and not np.allclose(after, before)  # the same core, configured
    assert first is not None and first.native.settings.posture_gain == 3.0
    np.testing.assert_array_equal(first.native.settings.Kd, ctrl.settings.Kd)
    _same_outputs(ctrl, [m])  # with Python's numbers for the new Kd and posture
