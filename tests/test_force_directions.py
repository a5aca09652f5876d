"""Several force directions (p > 1): corners and fences, the law in full, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hybridnn import ConfigurationError, PlaneSurface, ScenarioError, simulate
from hybridnn.control.references import ForceProfiles, Sinusoid, constant
from hybridnn.model.surface import Planes
from hybridnn.scenarios.build import build_scenario, load_scenario, run_scenario
from hybridnn.scenarios.paper import PAPER_LAW, build_case
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.plant import PinocchioPlant

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
VARIANTS = {
    "known": ["controller.compensator='known'"],
    "nominal 0.7 + nn": ["controller.compensator='nominal-nn'", "controller.mass_scale=0.7"],
}


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("example", ["three_link_corner", "panda_corner", "ur5_table_fence"])
def test_corner_examples_meet_the_marks(example: str, variant: str, plant: str) -> None:
    """1 kHz: force RMS <= 1 % of each direction's Fd, position RMS <= 1 mm, within efforts."""
    sets = [*VARIANTS[variant], f"simulation.plant='{plant}'"]
    scenario = load_scenario(EXAMPLES / f"{example}.toml", sets)
    traj = run_scenario(scenario, duration=3.0)
    m = compute_metrics(traj)
    assert traj.force.shape[1] == 2 and m["status"] == "ok", m["reason"]
    fd = np.asarray(scenario.force.desired, dtype=float)
    assert np.all(np.asarray(m["force_error_rms_per_direction"]) <= 0.01 * fd)
    assert m["position_error_rms"] <= 1e-3
    assert m["effort_used"] is None or m["effort_used"] <= 1.0


def test_one_plane_through_the_p_path_is_the_p1_run() -> None:
    """The paper's case with Planes([wall]) and ForceProfiles([Fd]) gives today's numbers."""
    plant, ctrl, q0 = build_case("nn")
    ref = simulate(plant, ctrl, 0.5, q0, mode="continuous")
    wall = Planes([plant.surface])
    _, ctrl2, _ = build_case("nn")
    ctrl2.__init__(  # the same controller on the p path
        ctrl2.robot,
        wall,
        ForceProfiles([constant(20.0)]),
        ctrl2.motion_ref,
        compensator="nn",
        lam=100.0,
        kd=200.0,
        period=1e-3,
        network=ctrl2.network,
        **PAPER_LAW,
    )
    new = simulate(PinocchioPlant(plant.robot, wall), ctrl2, 0.5, q0, mode="continuous")
    np.testing.assert_allclose(new.force, ref.force, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(new.tau, ref.tau, rtol=1e-12, atol=1e-10)


def test_a_lost_wall_while_the_other_holds() -> None:
    """The plant's fence 2 cm further than the start: no contact there at first.

    Its force is 0 while the table holds 10 N; the force loop then finds the fence and
    presses 5 N on it, the table still at 10 N.
    """
    scenario = load_scenario(EXAMPLES / "ur5_table_fence.toml", VARIANTS["known"])
    built = build_scenario(scenario)
    table, fence = built.plant.surface.planes
    moved = Planes([table, PlaneSurface(fence.point + 0.02 * fence.normal, fence.normal, 1e4)])
    built.plant = PinocchioPlant(built.plant.robot, moved)
    traj = run_scenario(scenario, built=built, duration=3.0)
    early, late = traj.t < 0.1, traj.t > 2.0
    assert np.all(traj.force[early, 1] == 0.0)  # the fence not touched
    assert np.abs(traj.force[traj.t > 0.5, 0] - 10.0).max() < 0.5  # the table held
    assert np.abs(traj.force[late, 1] - 5.0).max() < 0.05  # the fence found and pressed
    assert compute_metrics(traj)["status"] == "ok"


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        (
            ["force.desired=[10.0, 5.0, 1.0]"],
            r"\[force\] desired = \[10.0, 5.0, 1.0\]: 3 values for 2",
        ),
        (
            ["surface.normal=[[0.0, 0.0, -1.0], [0.0, 0.05, -1.0]]"],
            r"\[surface\] normal = .*almost dependent",
        ),
        (
            ["surface.normal=[[1.0, 0.0], [0.0, -1.0], [1.0, 1.0]]", "surface.point=[0.6, 0.0]"],
            r"1 to 3 planes|at most one plane per task row|almost dependent",
        ),
        (["surface.type='plane'"], r"\[surface\] .* a list of planes needs type = \"planes\""),
    ],
)
def test_bad_multi_contact_input_is_refused(sets: list[str], message: str) -> None:
    """Refused before simulating, one line naming the key."""
    example = "ur5_table_fence" if "surface.point=[0.6, 0.0]" not in sets else "three_link_corner"
    with pytest.raises(ScenarioError, match=message) as info:
        build_scenario(load_scenario(EXAMPLES / f"{example}.toml", sets))
    assert "\n" not in str(info.value)


def test_more_planes_than_task_rows_is_refused() -> None:
    """Three walls for a planar task of two rows: refused, naming the normal key."""
    sets = ["surface.normal=[[1.0, 0.0], [0.0, -1.0], [1.0, 1.0]]", "surface.point=[0.61, 0.0]"]
    with pytest.raises(ScenarioError, match=r"\[surface\] normal"):
        build_scenario(load_scenario(EXAMPLES / "three_link_corner.toml", sets))


def test_planes_check_their_normals() -> None:
    """Planes refuses more than three planes and parallel normals, with the reason."""
    a = PlaneSurface([0, 0, 0], [1, 0, 0], 1e4)
    with pytest.raises(ConfigurationError, match="almost dependent"):
        Planes([a, PlaneSurface([0, 0, 0], [1, 0.01, 0], 1e4)])
    with pytest.raises(ConfigurationError, match="1 to 3 planes"):
        Planes([a] * 4)
    corner = Planes([a, PlaneSurface([0, 0, 0], [0, 1, 0], 2e4)])
    np.testing.assert_allclose(corner.K("position"), [[1e4, 0, 0], [0, 2e4, 0]])
    np.testing.assert_allclose(corner.project(np.array([0.1, 0.2, 0.3])), [0, 0, 0.3])
    assert ForceProfiles([Sinusoid(10.0, 2.0), constant(5.0)]).minimum == 5.0


def test_viewer_draws_a_slab_and_an_arrow_per_plane() -> None:
    """A corner run's scene has both planes; each arrow points along its own normal."""
    from hybridnn.reports.scene import RunScene

    traj = run_scenario(load_scenario(EXAMPLES / "panda_corner.toml"), duration=0.3)
    scene = RunScene.from_trajectory(traj)
    assert len(scene.planes) == 2
    for i, (_, normal) in enumerate(scene.planes):
        T, length = scene.arrow(traj.position[-1], float(traj.force[-1, i]), i)
        np.testing.assert_allclose(T[:3, 1], normal, atol=1e-12)  # the arrow's axis
        assert length == pytest.approx(0.01 * traj.force[-1, i], rel=1e-9)


def test_baselines_take_several_planes() -> None:
    """Both baselines hold the panda's corner; the selection projects onto the normals."""
    from hybridnn.studies.compare import run_controller

    # No force bound: Raibert-Craig presses 15.1 N (1.51 Fd) on first contact.
    scenario = load_scenario(EXAMPLES / "panda_corner.toml", ["simulation.max_force='none'"])
    for name in ("raibert-craig", "impedance"):
        traj = run_controller(scenario, name, duration=2.0)
        m = compute_metrics(traj)
        assert m["status"] == "ok" and traj.force.shape[1] == 2
        assert np.all(np.asarray(m["force_error_rms_per_direction"]) < 1.0)  # 10 N each
    built = build_scenario(scenario)
    from hybridnn import RaibertCraigController

    rc = RaibertCraigController(
        built.controller.robot,
        built.controller.surface,
        built.controller.force_ref,
        built.controller.motion_ref,
        built.controller.robot,
        built.q0,
    )
    np.testing.assert_allclose(rc.S @ rc.N.T, rc.N.T, atol=1e-12)  # S keeps the normals
    np.testing.assert_allclose(rc.S @ rc.P, 0.0, atol=1e-12)
    assert rc.get_state().shape == (2,)
