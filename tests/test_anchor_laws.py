"""The anchor laws: each source's stated property, and a short run of each on the panda's table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hybridnn.control.anchors.admittance import AdmittanceController
from hybridnn.control.anchors.forward_dynamics import VirtualModel
from hybridnn.control.anchors.franka_force import FrankaForceController
from hybridnn.control.anchors.fzi_compliance import CartesianComplianceController
from hybridnn.control.anchors.fzi_force import CartesianForceController
from hybridnn.control.anchors.osc import OperationalSpaceController
from hybridnn.control.interface import Measurement
from hybridnn.control.references import Hold, constant
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.surface import PlaneSurface
from hybridnn.scenarios import baselines
from hybridnn.scenarios.build import build_scenario, load_scenario
from hybridnn.scenarios.registry import CONTROLLERS
from hybridnn.simulation.loop import simulate
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.plant import PinocchioPlant
from hybridnn.studies.compare import run_controller

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TABLE = EXAMPLES / "panda_table_circle.toml"
ANCHORS = {
    "admittance": baselines.admittance,
    "fzi-force": baselines.fzi_force,
    "fzi-compliance": baselines.fzi_compliance,
    "franka-force": baselines.franka_force,
    "osc": baselines.osc,
}
UNBOUNDED = "simulation.max_force='none'"


@pytest.fixture(scope="module", autouse=True)
def registered():
    """The anchors by name (the library registers them; registered here if it does not yet)."""
    added = [n for n in ANCHORS if n not in CONTROLLERS]
    for name in added:
        CONTROLLERS.register(name, ANCHORS[name])
    yield
    for name in added:
        CONTROLLERS.unregister(name)


@pytest.fixture(scope="module")
def table():
    """The panda on its table: the built scenario (arm, surface, start, tool rotation)."""
    scenario = load_scenario(TABLE, [UNBOUNDED])
    return build_scenario(scenario, 1.0)


def _law(cls, table, *, motion=None, surface=None, force=10.0, **kw):
    """A law on the table's arm, holding its start (or ``motion``), its own keywords."""
    h = table.hybrid
    x0 = h.robot.terms(table.q0, np.zeros(h.robot.nv)).position
    return cls(
        h.robot.copy(),
        surface or h.surface,
        constant(force),
        motion or Hold(x0),
        h.robot,
        table.q0,
        period=h.period,
        orientation=h.orientation,
        **kw,
    )


def _ideal_position_robot(ctrl, q0, steps, surface):
    """Run a joint-reference law on an arm that is where it is told (q <- q_cmd each period).

    Returns the last force [N] and the last output.
    """
    q, v = q0.copy(), np.zeros(ctrl.nv)
    ctrl.reset()
    for k in range(steps):
        x = ctrl.robot.terms(q, v).position
        force = surface.forces(x)
        out = ctrl.step(Measurement(k * ctrl.period, q, v, force))
        q, v = out.q_command, out.v_command
    return surface.forces(ctrl.robot.terms(q, v).position), out


# ---------------------------------------------------------------------- admittance


def test_admittance_damping_is_the_sources_formula(table) -> None:
    """``D = 2 zeta sqrt(M K)`` per axis: 229.79 N s/m along z with the source's 7.7 kg, 214.3 N/m."""
    ctrl = _law(AdmittanceController, table)
    expected = 2.0 * 2.828427 * np.sqrt(np.array(ctrl.mass) * np.array(ctrl.stiffness))
    np.testing.assert_allclose(ctrl.damping, expected, rtol=1e-12)
    assert ctrl.damping[2] == pytest.approx(229.79, abs=0.01)


def test_admittance_offset_follows_the_mass_damper_spring(table) -> None:
    """On an arm at its command, a constant 4 N against Fd = 10 N moves the tool as
    ``M x'' + (D + c M) x' + K x = Fd - F`` (the F/T filter first, ``c`` the joint
    damping) and settles at ``K x = F_ext - F_ref``: 6 N / 214.3 N/m = 28.0 mm into the
    table, within 1 %.
    """
    ctrl = _law(AdmittanceController, table)
    T, steps = ctrl.period, 8000
    q, v = table.q0.copy(), np.zeros(ctrl.nv)
    z0 = ctrl.robot.terms(q, v).position[2]
    depth = []
    for k in range(steps):
        out = ctrl.step(Measurement(k * T, q, v, np.array([4.0])))
        q, v = out.q_command, out.v_command
        depth.append(z0 - ctrl.robot.terms(q, v).position[2])
    depth = np.array(depth)
    # The same axis as an ODE: the filter (rate a / T), then the mass-damper-spring.
    M, K, D = ctrl.mass[2], ctrl.stiffness[2], ctrl.damping[2] + ctrl.joint_damping * ctrl.mass[2]
    rate = ctrl.filter_coefficient / T
    x = xd = f = 0.0
    model = []
    for _ in range(steps):
        f += T * rate * (6.0 - f)
        xd += T * (f - D * xd - K * x) / M
        x += T * xd
        model.append(x)
    model = np.array(model)
    assert depth[-1] == pytest.approx(6.0 / 214.3, rel=0.01)
    assert np.abs(depth - model).max() < 0.01 * 6.0 / 214.3


def test_admittance_refuses_a_zero_mass(table) -> None:
    """A mass of zero on an axis is refused, naming the parameter."""
    with pytest.raises(ConfigurationError, match="mass must be positive"):
        _law(AdmittanceController, table, mass=(1, 1, 0, 1, 1, 1))


# ---------------------------------------------------------------------- FZI


def test_fzi_virtual_model_is_light_links_and_a_unit_end_effector(table) -> None:
    """The solver's model: 0.1 kg per moving link, 1 kg at the tool, no gravity."""
    vm = VirtualModel(table.hybrid.robot)
    masses = [vm.model.inertias[i].mass for i in range(1, vm.model.njoints)]
    assert sum(masses) == pytest.approx(0.1 * 7 + 1.0, abs=1e-12)
    assert np.linalg.norm(vm.model.gravity.linear) == 0.0


def test_fzi_force_rests_where_the_net_force_vanishes(table) -> None:
    """On an arm at its command and a 2e3 N/m surface, the virtual arm comes to rest at
    ``J^T f = 0``: the force is Fd to 1e-6 N, the virtual velocity zero.
    """
    soft = PlaneSurface([0.0, 0.0, 0.45], [0.0, 0.0, -1.0], 2e3)
    ctrl = _law(CartesianForceController, table, surface=soft)
    force, out = _ideal_position_robot(ctrl, table.q0, 3000, soft)
    assert force[0] == pytest.approx(10.0, abs=1e-6)
    assert np.abs(out.v_command).max() < 1e-6


def test_fzi_compliance_rests_where_spring_and_force_balance(table) -> None:
    """With the path point on the surface, the spring K = 500 N/m and the force error
    balance: ``F = Fd / (1 + K / k)`` = 8 N on 2e3 N/m, to 1e-6 N.
    """
    soft = PlaneSurface([0.0, 0.0, 0.45], [0.0, 0.0, -1.0], 2e3)
    ctrl = _law(CartesianComplianceController, table, surface=soft)
    force, _ = _ideal_position_robot(ctrl, table.q0, 3000, soft)
    assert force[0] == pytest.approx(10.0 / (1.0 + 500.0 / 2e3), abs=1e-6)


# ---------------------------------------------------------------------- libfranka


def test_franka_pi_follows_its_smoothed_target() -> None:
    """With damped joints (5 N m s/rad, as a real arm's are), the PI presses its target
    smoothed at 0.001 per period: 10 (1 - e^-2) = 8.65 N at 2 s, within 0.05 N.
    """
    scenario = load_scenario(TABLE, [UNBOUNDED, "joints.damping=5.0"])
    traj = run_controller(scenario, "franka-force", 2.0)
    assert traj.force[-1, 0] == pytest.approx(10.0 * (1.0 - np.exp(-2.0)), abs=0.05)


def test_franka_integral_removes_a_wrong_gravity() -> None:
    """With a gravity model 5 % light (and damped joints, the target unsmoothed), the
    integral brings the force within 0.2 N of Fd by 2 s; the P term alone leaves 0.87 N.
    Nothing holds the arm's posture, so the tool slides some 4 cm on the table meanwhile.
    """
    sets = [
        UNBOUNDED,
        "joints.damping=5.0",
        "controller.compensator='nominal-nn'",
        "controller.mass_scale=0.95",
        "controller.type='franka-force'",
    ]
    built = build_scenario(load_scenario(TABLE, sets), 2.0)
    h, nominal = built.hybrid, built.controller.nominal
    finals = {}
    for k_i in (2.0, 0.0):
        ctrl = FrankaForceController(
            h.robot.copy(),
            h.surface,
            constant(10.0),
            h.motion_ref,
            nominal,
            built.q0,
            period=h.period,
            orientation=h.orientation,
            filter_gain=1.0,
            k_i=k_i,
            max_travel=None,
        )
        traj = simulate(built.plant, ctrl, 2.0, built.q0, dt=h.period, limits=built.limits)
        finals[k_i] = traj.force[-1, 0]
    assert finals[2.0] == pytest.approx(10.0, abs=0.2)
    assert abs(finals[0.0] - 10.0) > 0.6


# ---------------------------------------------------------------------- Isaac Lab OSC


def test_osc_motion_axes_are_decoupled(table) -> None:
    """In free space, with the arm's own model, a 1 cm step of the target along x is the
    critically damped ``e'' + 2 sqrt(Kp) e' + Kp e = 0`` (Kp = 100): within 3 % of the step
    along x, under 0.05 mm along the other motion axis (y). The wrench axis (z, the
    normal) has no motion control: the coupling of the task inertia moves it 1.5 mm.
    """
    h = table.hybrid
    robot = h.robot
    x0 = robot.terms(table.q0, np.zeros(robot.nv)).position
    away = PlaneSurface([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 1e4)  # never touched
    ctrl = _law(
        OperationalSpaceController, table, surface=away, force=0.0, motion=Hold(x0 + [0.01, 0, 0])
    )
    plant = PinocchioPlant(robot.copy(), away)
    traj = simulate(plant, ctrl, 0.6, table.q0, dt=h.period)
    w, t = 10.0, traj.t
    step = 0.01 * (1.0 - (1.0 + w * t) * np.exp(-w * t))
    moved = traj.position - x0
    assert np.abs(moved[:, 0] - step).max() < 0.03 * 0.01
    assert np.abs(moved[:, 1]).max() < 5e-5
    assert 1e-3 < np.abs(moved[:, 2]).max() < 2e-3


def test_osc_null_space_leaves_the_task_alone(table) -> None:
    """The null-space torque changes no task acceleration (dynamically consistent)."""
    h = table.hybrid
    robot = h.robot
    q = table.q0 + 0.05
    v = np.zeros(robot.nv)
    with_null = _law(OperationalSpaceController, table)
    without = _law(OperationalSpaceController, table, nullspace_stiffness=0.0)
    m = Measurement(0.0, q, v, np.array([3.0]))
    terms = robot.terms(q, v)
    acc = [robot.forward_dynamics(q, v, c.evaluate(m).tau) for c in (with_null, without)]
    assert np.abs(acc[0] - acc[1]).max() > 1e-3  # the joints move differently
    np.testing.assert_allclose(terms.J @ acc[0], terms.J @ acc[1], atol=1e-9)


# ---------------------------------------------------------------------- the table


def _late(traj, start: float) -> np.ndarray:
    return traj.force[traj.t >= start, 0]


def test_admittance_on_the_table() -> None:
    """Admittance settles at Fd k / (k + K) = 9.790 N on the circle (within 0.01 N at
    1.5 s, 0.07 N from 1 s on: its slow pole is 0.8 /s), under the default force bound
    (peak 14.0 N < 15 N).
    """
    traj = run_controller(load_scenario(TABLE), "admittance", 1.5)
    assert traj.meta["status"] == "ok"
    steady = 10.0 * 1e4 / (1e4 + 214.3)
    assert np.abs(_late(traj, 1.0) - steady).max() < 0.07
    assert traj.force[-1, 0] == pytest.approx(steady, abs=0.01)


def test_fzi_force_on_the_table_drifts() -> None:
    """FZI force control presses 9.7 N (within 0.4 N of Fd) but does not follow the path,
    and the tool slides along the frictionless table (its README: no error reduction on
    the axes without a target wrench): more than 2 cm off the path after 1.5 s.
    """
    traj = run_controller(load_scenario(TABLE), "fzi-force", 1.5)
    assert traj.meta["status"] == "ok"
    assert np.abs(_late(traj, 0.75) - 10.0).max() < 0.4
    assert np.linalg.norm(traj.position[-1, :2] - traj.x_desired[-1, :2]) > 0.02


def test_fzi_compliance_on_the_table() -> None:
    """FZI compliance control presses within 0.6 N of Fd while it follows the circle about
    1 cm behind (its spring pulls at 500 N/m, the virtual arm moves at its own pace).
    """
    traj = run_controller(load_scenario(TABLE), "fzi-compliance", 1.5)
    m = compute_metrics(traj)
    assert traj.meta["status"] == "ok"
    assert np.abs(_late(traj, 0.75) - 10.0).max() < 0.6
    assert 0.003 < m["position_error_rms"] < 0.015


def test_franka_on_the_frictionless_table_oscillates() -> None:
    """The libfranka example has no damping of its own: on the lossless table and joints its
    PI's force oscillation grows (a P term and an integral over a spring), past 1.5 Fd
    by 3.5 s, so the default bound fails it. Until 1.5 s it follows its smoothed target
    within 1 N.
    """
    traj = run_controller(load_scenario(TABLE, [UNBOUNDED]), "franka-force", 3.5)
    t, f = traj.t, traj.force[:, 0]
    early = (t > 0.2) & (t < 1.5)
    assert np.abs(f[early] - 10.0 * (1.0 - np.exp(-t[early]))).max() < 1.0
    assert f[t > 2.5].max() > 15.0
    assert np.std(f[(t > 2.5)]) > 2.0 * np.std(f[(t > 1.5) & (t < 2.5)])


def test_osc_on_the_table() -> None:
    """Isaac Lab's OSC: the mean force within 0.3 N of Fd, but undamped along the normal
    (its tutorial's simulator damps the contact; this table does not): the first touch
    peaks past 1.5 Fd and the force keeps oscillating; the path lags 2 zeta v / omega =
    2 cm (the target is taken as stationary).
    """
    traj = run_controller(load_scenario(TABLE, [UNBOUNDED]), "osc", 1.5)
    m = compute_metrics(traj)
    late = _late(traj, 0.75)
    assert abs(late.mean() - 10.0) < 0.3
    assert traj.force[:, 0].max() > 15.0
    assert late.std() > 0.1
    assert 0.015 < m["position_error_rms"] < 0.025


# ---------------------------------------------------------------------- both modes, the registry


@pytest.mark.parametrize("name", list(ANCHORS))
def test_anchor_runs_in_continuous_mode(name: str) -> None:
    """Each law runs through simulate in continuous time too, and its force stays within
    0.25 N of its sampled run's over 0.2 s (the sampled update is the Euler step of the
    same rates; the fastest of them, a 1 ms filter, differs most).
    """
    scenario = load_scenario(TABLE, [UNBOUNDED, f"controller.type='{name}'"])
    runs = {}
    for mode in ("sampled", "continuous"):
        one = scenario.replace("simulation", mode=mode)
        built = build_scenario(one, 0.2)
        runs[mode] = simulate(built.plant, built.controller, 0.2, built.q0, dt=0.001, mode=mode)
    assert runs["continuous"].meta["status"] == runs["sampled"].meta["status"]
    gap = np.abs(runs["continuous"].force[:, 0] - runs["sampled"].force[:, 0]).max()
    assert gap < 0.25


def test_anchors_are_named_in_a_scenario_and_in_compare(tmp_path: Path) -> None:
    """``[controller] type = "admittance"`` builds the law; compare takes the five names and
    runs them beside hybridnn.
    """
    from hybridnn.studies.compare import check_names, compare

    built = build_scenario(load_scenario(TABLE, ["controller.type='admittance'"]), 0.01)
    assert isinstance(built.controller, AdmittanceController)
    check_names(["hybridnn", *ANCHORS])
    names = ["hybridnn", "admittance", "osc"]
    rows = compare(load_scenario(TABLE), names, tmp_path / "cmp", duration=0.02)
    assert [r["controller"] for r in rows] == names
    assert (tmp_path / "cmp" / "compare.md").read_text().count("| admittance |") == 1


def test_anchors_refuse_a_moving_tool_rotation() -> None:
    """On a curved surface (a rotation that follows the normal) an anchor is refused, named."""
    from hybridnn.exceptions import ScenarioError

    scenario = load_scenario(EXAMPLES / "panda_sphere_polish.toml", ["controller.type='osc'"])
    with pytest.raises(ScenarioError, match="osc holds one tool rotation"):
        build_scenario(scenario, 0.01)
