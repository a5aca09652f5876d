"""Projectors (Eq. 7-12), d(J+)/dt, and qr'' against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from hybridnn import RobotModel
from hybridnn.control.decomposition import Damping, force_projectors, task_projection
from hybridnn.control.hybrid import HybridController
from hybridnn.control.references import ExponentialApproach, Sinusoid, constant
from hybridnn.model.surface import PlaneSurface


def test_projector_identities(three_link: RobotModel) -> None:
    """J J+ = I, J J- = 0, J- idempotent; K K+ = I, K- idempotent, K K- = 0."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, 3)
        t = three_link.terms(q, rng.uniform(-1, 1, 3))
        p = task_projection(t.J, t.Jdot, Damping(threshold=0.0))
        np.testing.assert_allclose(t.J @ p.Jp, np.eye(2), atol=1e-10)
        np.testing.assert_allclose(t.J @ p.Jm, 0, atol=1e-10)
        np.testing.assert_allclose(p.Jm @ p.Jm, p.Jm, atol=1e-10)
        assert np.linalg.matrix_rank(p.Jm, tol=1e-8) == 1  # n - m = 1
    K = PlaneSurface([0.5, 0, 0], [1, 1, 0], 1e4).K("position")
    K_plus, K_minus = force_projectors(K)
    np.testing.assert_allclose(K @ K_plus, [[1.0]], atol=1e-12)
    np.testing.assert_allclose(K_minus @ K_minus, K_minus, atol=1e-12)
    np.testing.assert_allclose(K @ K_minus, 0, atol=1e-9)


def test_paper_projectors(two_link: RobotModel) -> None:
    """For the paper's wall K+ = [1/kappa, 0]^T, K- = diag(0, 1), J+ = J^-1, J- = 0."""
    K_plus, K_minus = force_projectors(PlaneSurface([0.61, 0], [1, 0], 1e4).K("planar"))
    np.testing.assert_allclose(K_plus, [[1e-4], [0.0]])
    np.testing.assert_allclose(K_minus, np.diag([0.0, 1.0]))
    t = two_link.terms([-0.787, 1.574], [0.0, 0.0])
    p = task_projection(t.J, t.Jdot)
    np.testing.assert_allclose(p.Jp, np.linalg.inv(t.J), atol=1e-12)
    np.testing.assert_allclose(p.Jm, 0, atol=1e-12)
    assert p.damping == 0.0


def test_jplus_rate_against_finite_differences(three_link: RobotModel) -> None:
    """d(J+)/dt and d(J-)/dt equal central differences along q(t) = q0 + v t."""
    q0, v = np.array([0.3, 0.8, -0.4]), np.array([0.5, -0.7, 0.9])
    h = 1e-6

    def proj(s: float):
        t = three_link.terms(q0 + s * v, v)
        return task_projection(t.J, t.Jdot)

    p0, pp, pm = proj(0.0), proj(h), proj(-h)
    np.testing.assert_allclose(p0.Jp_dot, (pp.Jp - pm.Jp) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(p0.Jm_dot, (pp.Jm - pm.Jm) / (2 * h), atol=1e-6)


def test_damping_near_singularity(two_link: RobotModel) -> None:
    """At a stretched arm the pseudo-inverse is damped, bounded and reports its condition."""
    t = two_link.terms([0.2, 1e-4], [0.0, 0.0])
    p = task_projection(t.J, t.Jdot, Damping(threshold=0.05, max_damping=0.05))
    assert p.damping > 0.04
    assert p.condition > 1e3
    assert np.abs(p.Jp).max() < 1.0 / 0.05 * 2


def _qr_along_path(
    ctrl: HybridController, robot: RobotModel, surface: PlaneSurface, s: float, q0, v0, a0
):
    q = q0 + v0 * s + 0.5 * a0 * s * s
    v = v0 + a0 * s
    position = robot.kinematics(q)[0]
    return ctrl.evaluate(ctrl.measurement(s, q, v, [surface.force(position)]))


@pytest.mark.parametrize("at", [0.07, 0.4])  # during the default 0.2 s soft start, after
@pytest.mark.parametrize("arm", ["two_link", "three_link"])
def test_qr_ddot_against_finite_differences(arm: str, at: float, request) -> None:
    """Qr'' equals the central difference of qr' along a path in contact (posture term on)."""
    robot: RobotModel = request.getfixturevalue(arm)
    n = robot.nv
    surface = PlaneSurface([0.5, 0.0], [1.0, 0.3], 1e4)
    ctrl = HybridController(
        robot,
        surface,
        Sinusoid(20.0, -10.0, 1.3),
        ExponentialApproach([0.5, 0.0], [0.5, 0.4], 0.8),
        compensator="known",
        posture_gain=2.0 if n > 2 else 0.0,
        check_path=False,  # a reference across the surface, for the math
    )
    q0 = np.array([-0.6, 1.4, 0.5][:n]) if n == 3 else np.array([-0.7, 1.5])
    v0 = np.array([0.3, -0.2, 0.4][:n])
    a0 = np.array([0.5, 0.7, -0.3][:n])
    assert surface.force(robot.kinematics(q0)[0]) > 0  # in contact along the path
    h = 1e-6
    assert ctrl.soft_start == pytest.approx(0.2)
    mid = _qr_along_path(ctrl, robot, surface, at, q0, v0, a0)
    plus = _qr_along_path(ctrl, robot, surface, at + h, q0, v0, a0)
    minus = _qr_along_path(ctrl, robot, surface, at - h, q0, v0, a0)
    fd = (plus.qr_dot - minus.qr_dot) / (2 * h)
    np.testing.assert_allclose(mid.qr_ddot, fd, rtol=1e-5, atol=1e-5)


def test_square_jplus_rate_against_finite_differences(two_link: RobotModel) -> None:
    """For a square J the shortcut d(J^-1)/dt = -J^-1 J' J^-1 equals central differences."""
    q0, v = np.array([-0.7, 1.5]), np.array([0.4, -0.9])
    h = 1e-6

    def proj(s: float):
        t = two_link.terms(q0 + s * v, v)
        return task_projection(t.J, t.Jdot)

    p0, pp, pm = proj(0.0), proj(h), proj(-h)
    np.testing.assert_allclose(p0.Jp_dot, (pp.Jp - pm.Jp) / (2 * h), atol=1e-6)
    assert np.abs(p0.Jp_dot).max() > 0.1


@pytest.mark.parametrize("armed", [False, True])
def test_qr_ddot_with_the_touch_cap_against_finite_differences(two_link, armed: bool) -> None:
    """With the touch cap binding, qr'' is still the central difference of qr'.

    In free space the cap k sqrt(v_t^2 + 2 a g) changes with the gap g (its rate through
    g' = -n . x'); in the armed loading after a touch it is the constant k v_t.
    """
    q0, v0, a0 = np.array([-0.7, 1.5]), np.array([0.3, -0.2]), np.array([0.5, 0.7])
    at, h = 0.4, 1e-6
    q = q0 + v0 * at + 0.5 * a0 * at * at
    tip = two_link.kinematics(q)[0]  # at the checked time: 1 mm into the wall, or 4 mm short
    wall_x = tip[0] + (-0.001 if armed else 0.004)
    surface = PlaneSurface([wall_x, 0.0], [1.0, 0.0], 1e4)
    ctrl = HybridController(
        two_link,
        surface,
        constant(20.0),
        ExponentialApproach([wall_x, tip[1]], [wall_x, tip[1] + 0.3], 0.8),
        compensator="known",
        touch_speed=0.01,
        braking=1.0,
    )
    assert ctrl.soft_start > 0.0
    if armed:
        ctrl.touch.armed[:] = 1.0
    mid = _qr_along_path(ctrl, two_link, surface, at, q0, v0, a0)
    plus = _qr_along_path(ctrl, two_link, surface, at + h, q0, v0, a0)
    minus = _qr_along_path(ctrl, two_link, surface, at - h, q0, v0, a0)
    # the cap binds: the reference's normal speed is the cap's (below lambda Fd / k)
    assert (surface.force(tip) > 0) == armed
    gap = max(wall_x - tip[0], 0.0)
    cap = np.sqrt(0.01**2 + 2 * 1.0 * gap)
    normal_speed = (two_link.task_kinematics(q, v0)[0] @ mid.qr_dot)[0]
    assert normal_speed == pytest.approx(cap, rel=1e-9)
    assert cap < ctrl.lam * 20.0 / 1e4
    fd = (plus.qr_dot - minus.qr_dot) / (2 * h)
    np.testing.assert_allclose(mid.qr_ddot, fd, rtol=1e-5, atol=1e-5)
