"""Curved surfaces: their geometry, the law with a moving normal, closed loops on them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import erd_arm

from hybridnn import ConfigurationError, HybridController, PinocchioPlant, RobotModel, simulate
from hybridnn.control.decomposition import force_projector_rates, force_projectors
from hybridnn.control.references import Line, Sinusoid, constant
from hybridnn.control.surface_path import NormalOrientation, SurfacePath
from hybridnn.model.curved import Cylinder, ImplicitSurface, Sphere
from hybridnn.model.heightmap import HeightMap
from hybridnn.model.ik import solve_start
from hybridnn.model.rotations import tool_axis_rotation
from hybridnn.simulation.metrics import compute_metrics

H = 1e-6
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
CENTER = np.array([0.5, 0.0, 0.3])


def _bump() -> HeightMap:
    xs = np.arange(20) * 0.02
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    return HeightMap(0.3 + 0.02 * np.exp(-((X - 0.2) ** 2 + (Y - 0.2) ** 2) / 0.005), 0.02)


def _ball_phi(x: np.ndarray) -> float:
    return float(0.15**2 - np.sum((x - CENTER) ** 2))


def _ball_grad(x: np.ndarray) -> np.ndarray:
    return -2.0 * (x - CENTER)


SURFACES = {
    "sphere": lambda: Sphere(CENTER, 0.15, 1e4),
    "bowl": lambda: Sphere(CENTER, 0.15, 1e4, "inside"),
    "pipe": lambda: Cylinder(CENTER, [0.0, 1.0, 0.2], 0.1, 1e4),
    "bore": lambda: Cylinder(CENTER, [0.0, 1.0, 0.0], 0.1, 1e4, "inside"),
    "heightmap": _bump,
    "implicit": lambda: ImplicitSurface(_ball_phi, _ball_grad, 1e4, [0.5, 0.0, 0.46]),
}


def _fd(f, x: np.ndarray, h: float = H) -> np.ndarray:
    """Central differences of ``f`` at ``x``: columns along each coordinate."""
    return np.column_stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(x.size)])


@pytest.mark.parametrize("name", SURFACES)
def test_the_normal_and_its_rate_against_finite_differences(name: str) -> None:
    """``n = grad d`` (exact distances), ``H = grad n``, the projection on the surface."""
    s = SURFACES[name]()
    rng = np.random.default_rng(1)
    for _ in range(3):
        x = s.anchor + 0.003 * rng.standard_normal(3)
        d, n, Hn = s.geometry(x)
        assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(Hn, _fd(lambda y: s.geometry(y)[1], x), atol=1e-7)
        grad_d = _fd(lambda y: np.array([s.geometry(y)[0]]), x)[0]
        # an implicit surface's distance is first-order: its gradient is n only on it
        tolerance = 1e-7 if name != "implicit" else 2.0 * abs(d) / 0.15 + 1e-7
        np.testing.assert_allclose(grad_d, n, atol=tolerance)
        if name != "implicit":
            assert s.penetration(s.project(x)) == pytest.approx(0.0, abs=1e-12)
        assert s.local(x).penetration(x) == pytest.approx(d, abs=1e-12)


@pytest.mark.parametrize("name", ["sphere", "pipe", "heightmap"])
def test_the_charts_rates_against_finite_differences(name: str) -> None:
    """``p(u)`` lies on the surface; its first and second derivatives are exact."""
    s = SURFACES[name]()
    u = np.array([0.213, 0.247]) if name == "heightmap" else np.array([0.4, -0.7])  # off knots
    p, P, P2 = s.chart(u)
    assert s.penetration(p) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(P, _fd(lambda w: s.chart(w)[0], u), atol=1e-8)
    for i in range(2):
        column = _fd(lambda w, i=i: s.chart(w)[1][:, i], u)
        np.testing.assert_allclose(P2[:, :, i], column, atol=1e-7)
    with pytest.raises(ConfigurationError, match="no coordinates of its own"):
        SURFACES["implicit"]().chart(u)


def test_projector_rates_against_finite_differences() -> None:
    """``d(K+)/dt`` and ``d(K-)/dt`` of a moving ``K`` (one and two rows)."""
    rng = np.random.default_rng(2)
    for p in (1, 2):
        K0, K1 = rng.standard_normal((p, 6)), rng.standard_normal((p, 6))
        t = 0.3
        K = K0 + np.sin(t) * K1
        Kp_dot, Km_dot = force_projector_rates(K, np.cos(t) * K1, force_projectors(K)[0])
        plus = force_projectors(K0 + np.sin(t + H) * K1)
        minus = force_projectors(K0 + np.sin(t - H) * K1)
        np.testing.assert_allclose(Kp_dot, (plus[0] - minus[0]) / (2 * H), atol=1e-7)
        np.testing.assert_allclose(Km_dot, (plus[1] - minus[1]) / (2 * H), atol=1e-7)


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    return erd_arm("panda", "position")


@pytest.fixture(scope="module")
def panda_pose() -> RobotModel:
    return erd_arm("panda", "pose")


def _latitude_circle(sphere: Sphere) -> SurfacePath:
    lat = np.deg2rad(60.0)  # a 7.5 cm circle at 0.1 m/s
    return SurfacePath(sphere, [lat, 0.0], [0.0, 0.1 / (sphere.radius * np.cos(lat))])


@pytest.mark.parametrize("name", ["sphere", "heightmap"])
def test_qr_ddot_on_a_curved_surface_against_finite_differences(panda, name: str) -> None:
    """With ``K(x)``: ``qr''`` is the derivative of ``qr'`` along a path in contact."""
    surface = Sphere([0.45, 0.0, 0.25], 0.15, 1e4) if name == "sphere" else _bump()
    start = surface.chart(np.array([np.deg2rad(60.0), 0.0]) if name == "sphere" else [0.15, 0.2])[0]
    q0 = solve_start(panda, start, seed_configuration=panda.reference_configuration).q
    path = Line(start, [0.0, 1.0, 0.0], 0.1)  # across the surface: the math, not a task
    ctrl = HybridController(
        panda, surface.with_anchor(start), Sinusoid(10.0, -3.0, 1.3), path,
        compensator="known", posture_gain=1.0, check_path=False,
    )  # fmt: skip
    rng = np.random.default_rng(3)
    v0, a0 = 0.2 * rng.standard_normal(panda.nv), 0.3 * rng.standard_normal(panda.nv)
    n0 = surface.local(start).normal
    dq = np.linalg.pinv(panda.task_kinematics(q0, np.zeros(panda.nv))[0]) @ (0.002 * n0)
    q0 = q0 + dq  # 2 mm into the surface: in contact along the path

    def at(s: float):
        q, v = q0 + v0 * s + 0.5 * a0 * s * s, v0 + a0 * s
        F = [surface.force(panda.kinematics(q)[0])]
        return ctrl.evaluate(ctrl.measurement(0.4 + s, q, v, F))

    mid = at(0.0)
    assert ctrl.moving is not None and mid.qr_ddot.shape == (panda.nv,)
    fd = (at(H).qr_dot - at(-H).qr_dot) / (2 * H)
    np.testing.assert_allclose(mid.qr_ddot, fd, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_the_panda_presses_a_sphere_along_a_circle_of_latitude(panda, mode: str) -> None:
    """10 N on a 0.15 m sphere, known model: within 0.1 % of Fd and 0.05 mm, both modes."""
    sphere = Sphere([0.45, 0.0, 0.25], 0.15, 1e4)
    path = _latitude_circle(sphere)
    start = path(0.0).value
    sphere = sphere.with_anchor(start)
    q0 = solve_start(panda, start, seed_configuration=panda.reference_configuration).q
    ctrl = HybridController(
        panda, sphere, constant(10.0), path, compensator="known", rest_posture=q0
    )
    traj = simulate(PinocchioPlant(panda.copy(), sphere), ctrl, 1.5, q0, mode=mode)
    m = compute_metrics(traj, window_start=0.5)
    assert m["status"] == "ok", m["reason"]
    assert m["force_error_rms"] < 0.01 and m["force_peak"] < 10.1
    assert m["position_error_rms"] < 5e-5


def test_a_continuous_run_is_not_held_by_the_torque_rate_limit(panda) -> None:
    """The default rate limit acts between sampled steps: a continuous run is not frozen."""
    sphere = Sphere([0.45, 0.0, 0.25], 0.15, 1e4)
    start = _latitude_circle(sphere)(0.0).value
    plane = sphere.local(start)
    q0 = solve_start(panda, start, seed_configuration=panda.reference_configuration).q
    ctrl = HybridController(panda, plane, constant(10.0), Line(start, [0.0, 1.0, 0.0], 0.1))
    assert ctrl.torque_rate_limit is not None  # "urdf", the default
    traj = simulate(PinocchioPlant(panda.copy(), plane), ctrl, 1.5, q0, mode="continuous")
    assert traj.meta["status"] == "ok", traj.meta["reason"]


def test_the_tool_follows_the_normal_in_a_pose_task(panda_pose) -> None:
    """``Rd(t)`` keeps the tool's z axis on the normal; ``qr''`` matches its differences."""
    sphere = Sphere([0.45, 0.0, 0.25], 0.15, 1e4)
    path = _latitude_circle(sphere)
    start = path(0.0).value
    sphere = sphere.with_anchor(start)
    R0 = tool_axis_rotation(sphere.tangent().normal)
    orientation = NormalOrientation(sphere, path, R0)
    for t in (0.5, 1.7):
        Rd, w, a = orientation(t)
        np.testing.assert_allclose(Rd[:, 2], sphere.local(path(t).value).normal, atol=1e-12)
        h = 1e-3
        spin = pin.log3(orientation.rotation(t + h) @ orientation.rotation(t - h).T) / (2 * h)
        np.testing.assert_allclose(w, spin, atol=1e-6)
        np.testing.assert_allclose(
            a, (orientation(t + h)[1] - orientation(t - h)[1]) / (2 * h), atol=1e-4
        )
    with pytest.raises(ConfigurationError, match="turns the tool along the normal"):
        NormalOrientation(sphere, path, R0, max_rate=0.1)
    q0 = solve_start(panda_pose, start, R0, seed_configuration=panda_pose.reference_configuration).q
    ctrl = HybridController(
        panda_pose, sphere, Sinusoid(10.0, -3.0, 1.3), path, orientation=orientation,
        compensator="known", posture_gain=1.0,
    )  # fmt: skip
    rng = np.random.default_rng(4)
    v0, a0 = 0.2 * rng.standard_normal(panda_pose.nv), 0.3 * rng.standard_normal(panda_pose.nv)
    n0 = sphere.tangent().normal
    J0 = panda_pose.task_kinematics(q0, np.zeros(panda_pose.nv))[0]
    q0 = q0 + np.linalg.pinv(J0) @ np.r_[0.002 * n0, 0.0, 0.0, 0.0]  # pressed 2 mm in

    def at(s: float):
        q, v = q0 + v0 * s + 0.5 * a0 * s * s, v0 + a0 * s
        F = [sphere.force(panda_pose.kinematics(q)[0])]
        return ctrl.evaluate(ctrl.measurement(0.8 + s, q, v, F))

    fd = (at(H).qr_dot - at(-H).qr_dot) / (2 * H)
    np.testing.assert_allclose(at(0.0).qr_ddot, fd, rtol=1e-5, atol=1e-4)
    q_start = solve_start(
        panda_pose, start, R0, seed_configuration=panda_pose.reference_configuration
    ).q
    traj = simulate(PinocchioPlant(panda_pose.copy(), sphere), ctrl, 1.5, q_start)
    m = compute_metrics(traj, window_start=0.5)
    assert m["status"] == "ok", m["reason"]
    assert m["force_error_rms"] < 0.01 and m["position_error_rms"] < 5e-5
    tilt = [
        np.arccos(min(1.0, panda_pose.kinematics(q)[1][:, 2] @ sphere.local(x).normal))
        for q, x in zip(traj.q[500:], traj.position[500:], strict=True)
    ]
    assert max(tilt) < 1e-3  # the tool's axis stays on the normal [rad]


def test_the_height_maps_cells_are_its_spline() -> None:
    """Each cell's bicubic gives SciPy's spline: heights, slopes and curvatures (1e-8)."""
    s = _bump()
    rng = np.random.default_rng(5)
    for u in rng.uniform(0.0, 0.38, (50, 2)):
        p, P, P2 = s.chart(u)
        spline = [float(s.spline(u[0], u[1], dx=i, dy=j, grid=False)) for i, j in
                  ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))]  # fmt: skip
        ours = [p[2], P[2, 0], P[2, 1], P2[2, 0, 0], P2[2, 0, 1], P2[2, 1, 1]]
        np.testing.assert_allclose(ours, spline, rtol=1e-8, atol=1e-8)
    with pytest.raises(ConfigurationError, match="at least 4 x 4"):
        HeightMap(np.zeros((3, 5)), 0.01)


@pytest.mark.parametrize("example", ["panda_sphere_polish", "ur5_pipe_helix"])
def test_mujocos_sphere_and_cylinder_give_the_surfaces_stiffness(example: str) -> None:
    """MuJoCo's own geoms, calibrated at the start like a plane's; a short run holds Fd."""
    from hybridnn.scenarios.build import build_scenario, load_scenario, run_scenario

    scenario = load_scenario(EXAMPLES / f"{example}.toml", ['simulation.plant="mujoco"'])
    built = build_scenario(scenario, 1.0)
    assert built.plant.calibration["relative_error"] < 1e-3
    m = compute_metrics(run_scenario(scenario, duration=1.0, built=built), window_start=0.5)
    assert m["status"] == "ok" and m["force_error_rms"] < 0.01, m["reason"]


def test_mujocos_height_field_is_refused_at_the_start_check() -> None:
    """Its triangle contacts do not give K d: the plant says so instead of running."""
    from hybridnn import ScenarioError
    from hybridnn.scenarios.build import build_scenario, load_scenario

    scenario = load_scenario(EXAMPLES / "xarm7_heightmap_bump.toml", ['simulation.plant="mujoco"'])
    with pytest.raises(ScenarioError, match="does not give its stiffness"):
        build_scenario(scenario, 1.0)


def test_the_normal_estimate_removes_the_drag_along_the_slip() -> None:
    """``f = F n - mu F t`` sliding along ``t``: the estimate converges to ``n``."""
    from hybridnn.control.interface import Measurement
    from hybridnn.control.normal_estimate import EstimatedNormal
    from hybridnn.model.surface import PlaneSurface

    est = EstimatedNormal(PlaneSurface([0, 0, 0.4], [0, 0, -1], 1e4), tau=0.02)
    n = np.array([0.0, 0.3, -1.0]) / np.linalg.norm([0.0, 0.3, -1.0])  # the true normal
    t = np.cross(n, [1.0, 0.0, 0.0])  # sliding across it
    wrench = np.r_[10.0 * n - 0.4 * 10.0 * t, 0.0, 0.0, 0.0]
    m = Measurement(0.0, np.zeros(7), np.zeros(7), np.array([0.0]), wrench)
    for _ in range(1000):  # 50 time constants at 1 kHz
        out = est.observe(m, 0.05 * t, 1e-3)
    np.testing.assert_allclose(est.normal, n, atol=1e-9)
    assert out.force[0] == pytest.approx(10.0, rel=1e-9)  # f . n: the drag left out
    held = est.normal.copy()
    est.observe(m, 0.05 * n, 1e-3)  # pressing in, not sliding: held
    np.testing.assert_array_equal(est.normal, held)
    with pytest.raises(ConfigurationError, match="needs a 6-axis sensor"):
        est.observe(m._replace(wrench=None), 0.05 * t, 1e-3)


@pytest.mark.parametrize(
    "mu",
    [
        0.0,
        pytest.param(
            0.5,
            marks=pytest.mark.xfail(
                strict=True,
                reason="a lag that grows as the ball falls away under the told plane: "
                "0.32 N at 2.5 s (0.13 N with the former integral of F - Fd, which the "
                "integral of K J r does not replace on a surface the estimate follows)",
            ),
        ),
    ],
)
def test_a_sphere_told_as_a_plane_holds_within_2_percent(mu: float) -> None:
    """The tangent plane told, the normal estimated: within 2 % of Fd along 10 cm."""
    from hybridnn.scenarios.build import load_scenario, run_scenario

    scenario = load_scenario(
        EXAMPLES / "panda_unknown_sphere.toml", [f"surface.friction={mu}", "settle=0.5"]
    )
    traj = run_scenario(scenario, duration=2.5)
    m = compute_metrics(traj)
    assert m["status"] == "ok", m["reason"]
    assert m["force_error_max"] < 0.2  # 2 % of 10 N, after the loading
    travel = np.linalg.norm(np.diff(traj.x, axis=0), axis=1).sum()
    assert travel > 0.1


@pytest.mark.parametrize("name", ["sphere", "pipe", "heightmap"])
def test_a_path_in_surface_coordinates_against_finite_differences(name: str) -> None:
    """``xd`` on the surface, ``xd'`` tangent to it, both rates the differences' (ramp on)."""
    s = SURFACES[name]()
    start = [0.15, 0.1] if name == "heightmap" else [0.5, 0.2]
    path = SurfacePath(s, start, [0.03, 0.04] if name == "heightmap" else [0.3, 0.5])
    h = 1e-5
    for t in (0.05, 0.6):
        ref = path(t)
        assert s.penetration(ref.value) == pytest.approx(0.0, abs=1e-12)
        assert abs(s.local(ref.value).normal @ ref.rate) < 1e-12  # tangent
        np.testing.assert_allclose(path.point(t), ref.value, atol=1e-15)
        np.testing.assert_allclose(
            ref.rate, (path(t + h).value - path(t - h).value) / (2 * h), atol=1e-8
        )
        np.testing.assert_allclose(
            ref.accel, (path(t + h).rate - path(t - h).rate) / (2 * h), atol=1e-7
        )
