"""The compiled kernels against their Python functions, the SO(3) log against Pinocchio's,
and a whole run with the compiler off (``HYBRIDNN_JIT=0``) against the compiled one.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from hybridnn import _jit
from hybridnn.control import (
    decomposition,
    kernels,
    network,
    network_kernels,
    references,
    shaping,
)
from hybridnn.model import rotations, terms
from hybridnn.simulation import kernels as sim

RNG = np.random.default_rng(11)
E0, E00 = np.zeros(0), np.zeros((0, 0))


def _same(a: Any, b: Any, rtol: float = 1e-12) -> None:
    """Equal results, array by array (scalars and flags too), to ``rtol``."""
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _same(x, y, rtol)
    elif a is None:
        assert b is None
    else:
        np.testing.assert_allclose(
            np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=rtol, atol=1e-13
        )


def _both(fn: Callable[..., Any], *args: Any) -> None:
    """``fn`` compiled and its Python function give the same outputs (buffers included)."""
    copies = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
    _same(fn(*args), fn.py_func(*copies))  # type: ignore[attr-defined]
    for a, c in zip(args, copies, strict=True):
        if isinstance(a, np.ndarray):
            np.testing.assert_allclose(a, c, rtol=1e-12, atol=1e-13)


def test_the_kernels_are_compiled_in_the_test_environment() -> None:
    """Numba is a dependency: the tests exercise the compiled path (the pure one below)."""
    assert _jit.COMPILED
    assert hasattr(kernels.hybrid_reference, "signatures")


@pytest.mark.parametrize("shape", [(2, 3), (6, 7), (3, 3)])
def test_small_products_equal_numpy(shape: tuple[int, int]) -> None:
    A, B = RNG.standard_normal(shape), RNG.standard_normal((shape[1], 4))
    x = RNG.standard_normal(shape[1])
    np.testing.assert_allclose(_jit.mm(A, B), A @ B, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(_jit.mv(A, x), A @ x, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(_jit.mm(A.T, A), A.T @ A, rtol=1e-13, atol=1e-14)  # a view


@pytest.mark.parametrize(("m", "n", "threshold"), [(2, 2, 0.02), (3, 7, 0.02), (6, 7, 5.0)])
def test_projection_and_reference_rates(m: int, n: int, threshold: float) -> None:
    """Square, redundant, and damped (a threshold above the smallest singular value)."""
    J, Jd = RNG.standard_normal((m, n)), RNG.standard_normal((m, n))
    _both(decomposition.projection, J, Jd, threshold, 0.05)
    Jp, Jm, Jpd, Jmd, *_ = decomposition.projection(J, Jd, threshold, 0.05)
    K = RNG.standard_normal((1, m))
    Kp, Km = decomposition.force_projectors(K)
    vf, vfd = RNG.standard_normal(1), RNG.standard_normal(1)
    vx, vxd = RNG.standard_normal(m), RNG.standard_normal(m)
    qd, qdd = RNG.standard_normal(n), RNG.standard_normal(n)
    none, Kpd, Kmd = np.zeros((0, 0)), RNG.standard_normal((m, 1)), RNG.standard_normal((m, m))
    for a, b in ((qd, qdd), (E0, E0)):
        for rates in ((none, none), (Kpd, Kmd)):  # a plane's K, a moving normal's
            _both(
                decomposition.reference_rates, Jp, Jm, Jpd, Jmd, Kp, Km, *rates, vf, vfd, vx,
                vxd, a, b,
            )  # fmt: skip


def _rotation(angle: float) -> np.ndarray:
    axis = RNG.standard_normal(3)
    return pin.exp3(angle * axis / np.linalg.norm(axis))


@pytest.mark.parametrize(
    "angle", [0.0, 1e-9, 1e-5, 3e-5, 1e-4, 0.3, 1.5, 3.0, np.pi - 1e-3, np.pi - 2e-4, np.pi - 1e-7]
)
def test_log3_and_jlog3_equal_pinocchio(angle: float) -> None:
    """Small angles (the series), the general formula, and near pi (the symmetric part)."""
    R = _rotation(angle)
    tol = 1e-9 if angle < np.pi - 1e-3 else 1e-6  # acos-based near pi: conditioning
    for fn in (rotations.log3, rotations.log3.py_func):
        np.testing.assert_allclose(fn(R), pin.log3(R), atol=tol)
    for fn in (rotations.jlog3, rotations.jlog3.py_func):
        np.testing.assert_allclose(fn(R), pin.Jlog3(R), atol=max(tol, 1e-9))


def test_orientation_error_rate_is_the_derivative_of_the_log() -> None:
    """d/dt log3(R(t) Rd^T) = D omega for R' = [omega] R (central differences)."""
    R0, Rd, omega = _rotation(0.7), _rotation(0.4), RNG.standard_normal(3)
    e, D = rotations.orientation_error(R0, Rd)
    h = 1e-6
    plus = rotations.orientation_error(pin.exp3(h * omega) @ R0, Rd)[0]
    minus = rotations.orientation_error(pin.exp3(-h * omega) @ R0, Rd)[0]
    np.testing.assert_allclose((plus - minus) / (2 * h), D @ omega, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(e, pin.log3(R0 @ Rd.T), atol=1e-12)


def _reference_args(
    m: int, n: int, pose: bool, posture: bool, s: float, moving: bool = False
) -> list[Any]:
    nx = 2 if m == 2 else 3
    J, Jd = RNG.standard_normal((m, n)), RNG.standard_normal((m, n))
    K = np.zeros((1, m))
    K[0, 0] = 1e4
    Kp, Km = decomposition.force_projectors(K)
    R, Rd = (_rotation(0.2), _rotation(0.1)) if pose else (E00, E00)
    qd = (RNG.standard_normal(n), RNG.standard_normal(n)) if posture else (E0, E0)
    refs = [RNG.standard_normal(1) for _ in range(3)] + [RNG.standard_normal(nx) for _ in range(3)]
    v, x, F = RNG.standard_normal(n), RNG.standard_normal(nx), np.array([5.0])
    offsets = np.array([0.6])  # the approach cap: the plane 0.6 m along its normal
    rates = (RNG.standard_normal((m, 1)), RNG.standard_normal((m, m))) if moving else (E00, E00)
    gains = kernels.ReferenceGains(K, Kp, Km, 50.0, 0.02, 0.02, offsets, 0.01, 1.0, 25.0, *rates)
    fd, xd = references.Reference(*refs[:3]), references.Reference(*refs[3:])
    spin = (RNG.standard_normal(3), RNG.standard_normal(3)) if moving and pose else (E0, E0)
    return [
        *(J, Jd, v, x, F, *fd, *xd, R, Rd, *spin, *gains, *qd, s, 3.0),
        *(np.ones(1), np.array([0.3]), np.zeros(5 * n)),  # armed, I, the buffer
    ]


@pytest.mark.parametrize(
    ("m", "n", "pose", "posture", "s"),
    [(2, 2, False, False, 1.0), (6, 7, True, True, 0.4), (3, 7, False, True, 1.0)],
)
@pytest.mark.parametrize("moving", [False, True])  # a plane; a curved surface's moving normal
def test_hybrid_reference(
    m: int, n: int, pose: bool, posture: bool, s: float, moving: bool
) -> None:
    _both(kernels.hybrid_reference, *_reference_args(m, n, pose, posture, s, moving))


def test_hybrid_reference_out_of_contact_has_no_force_rate() -> None:
    """F <= 0 (or NaN): F' = 0 in v_f' (the surface is not touched along that direction)."""
    args = _reference_args(2, 2, False, False, 1.0)
    touching = np.zeros(10)
    kernels.hybrid_reference(*args[:-1], touching)
    args[4] = np.array([0.0])
    free = np.zeros(10)
    kernels.hybrid_reference(*args[:-1], free)
    assert not np.allclose(touching[:2], free[:2])
    args[11] = args[12] = E00  # no change expected from the orientation arguments
    _both(kernels.hybrid_reference, *args)


@pytest.mark.parametrize(
    "law", [network_kernels.LAW_PAPER, network_kernels.LAW_SIGMA, network_kernels.LAW_E]
)
@pytest.mark.parametrize("matrix_rates", [False, True])
def test_network_kernels(law: int, matrix_rates: bool) -> None:
    n, N, n_in = 3, 5, 10
    W, V = RNG.standard_normal((N + 1, n)), RNG.standard_normal((n_in + 1, N))
    scale, gamma = RNG.uniform(0.5, 2, n_in + 1), np.diag(RNG.uniform(1, 2, n))
    y = RNG.standard_normal(n_in + 1)
    _both(network_kernels.forward_pass, W, V, y, scale, gamma)
    _both(network_kernels.forward_pass, W, V, y, E0, E00)
    _, ys, sig = network_kernels.forward_pass(W, V, y, scale, gamma)
    r = RNG.standard_normal(n)
    Fw = np.diag(RNG.uniform(1, 2, N + 1)) if matrix_rates else E00
    Gv = np.diag(RNG.uniform(1, 2, n_in + 1)) if matrix_rates else E00
    _both(network_kernels.tuning_rates, W, V, ys, sig, r, gamma, 3.0, Fw, 2.0, Gv, law, 0.1)


@pytest.mark.parametrize("with_network", [False, True])
@pytest.mark.parametrize("with_wrench", [False, True])
def test_hybrid_command_and_limits(with_network: bool, with_wrench: bool) -> None:
    m, n, N = 3, 4, 5
    net = network.Network(2 * n + n + 1, n, N, init_scale=0.3)
    net.W = RNG.standard_normal(net.W.shape)
    settings = net.kernel_settings if with_network else network.NO_NETWORK
    buf = np.concatenate([RNG.standard_normal(5 * n), np.zeros(net.size if with_network else 0)])
    J, h, Kd = RNG.standard_normal((m, n)), RNG.standard_normal(n), np.diag(RNG.uniform(1, 9, n))
    F, normals = np.array([5.0]), np.array([[0.0, 0.0, -1.0]])
    wrench = RNG.standard_normal(6) if with_wrench else E0
    q, v = RNG.standard_normal(n), RNG.standard_normal(n)
    for last, change, limit in ((E0, E0, E0), (np.zeros(n), np.full(n, 0.1), np.full(n, 50.0))):
        bounds = shaping.CommandBounds(last, change, limit)
        args = [J, h, Kd, F, normals, wrench, q, v, *bounds, *settings, buf]
        _both(kernels.hybrid_command, *args)
    _both(
        shaping.limit_command,
        RNG.standard_normal(n) * 9,
        np.zeros(n),
        np.full(n, 1.0),
        np.full(n, 5.0),
    )
    cut_tau, cut = shaping.limit_command(np.array([3.0, -9.0]), E0, E0, np.array([5.0, 5.0]))
    np.testing.assert_array_equal(cut_tau, [3.0, -5.0])
    assert cut


def test_plant_kernels() -> None:
    n, p = 5, 2
    position, J6 = RNG.standard_normal(3), RNG.standard_normal((6, n))
    v, tau = RNG.standard_normal(n), RNG.standard_normal(n)
    normals = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    points = position - 0.01 * normals  # both planes pressed 1 cm
    k, mu = np.array([1e4, 2e4]), np.array([0.3, 0.0])
    for vel, half in ((v, -1.0), (E0, -1.0), (v, 1e-3)):
        _both(
            sim.plane_contact,
            position,
            J6[:3],
            vel,
            points,
            normals,
            k,
            mu,
            0.0,
            half,
            1e-3,
            np.zeros(p + 6),
        )
    out = np.zeros(p + 6)
    sim.plane_contact(position, J6[:3], E0, points, normals, k, mu, 0.0, -1.0, 1e-3, out)
    np.testing.assert_allclose(out[:p], [100.0, 200.0])
    np.testing.assert_allclose(out[p:], [200.0, 0.0, -100.0, 0, 0, 0])
    b, c = RNG.uniform(0, 1, n), RNG.uniform(0, 1, n)
    _both(sim.net_torque, tau, J6[:3], out[p : p + 3], v, b, c, 0.01)
    H = np.eye(4)
    H[:3, 3] = position
    _both(sim.contact_drive, H, J6, v, tau, points, normals, k, mu, 0.0, -1.0, 1e-3, b, c, 0.01)
    a = [RNG.standard_normal(n) for _ in range(9)]
    _both(sim.stage_state, a[0], a[1], a[2], a[3], 0.5e-3)
    _both(sim.rk4_finish, *a, 1e-3)
    _both(sim.axpy, a[0], 0.3, a[1])
    _both(sim.rk4_increment, a[0], a[1], a[2], a[3], 1e-3)
    _both(terms.polarization, a[0], a[1])
    _both(network_kernels.frobenius, a[0])
    _both(network_kernels.euler_step, a[0].copy(), 1e-3, a[1])


@pytest.mark.parametrize(
    ("tau", "v", "code"),
    [([1.0, 2.0], [0.1, 0.2], 0), ([np.nan, 0.0], [0.0, 0.0], 1), ([2e4, 0.0], [0.0, 0.0], 2),
     ([1.0, 60.0], [0.0, 0.0], 3), ([1.0, 2.0], [0.0, 90.0], 4)],
)  # fmt: skip
def test_breach_codes(tau: list[float], v: list[float], code: int) -> None:
    q, effort = np.zeros(2), np.array([50.0, 50.0])
    got = sim.breach(q, np.array(v), np.array(tau), effort, 1e4, 50.0)
    assert got[0] == code
    assert sim.breach.py_func(q, np.array(v), np.array(tau), effort, 1e4, 50.0)[0] == code
    if code == 3:
        assert got[1] == 1 and got[2] == 60.0


_RUN = """
import json, sys
from hybridnn import _jit
from hybridnn.scenarios.paper import run_case
from hybridnn.simulation.metrics import compute_metrics
out = {"compiled": _jit.COMPILED}
for mode in ("continuous", "sampled"):
    traj = run_case("nominal-nn", duration=0.3, mode=mode)
    out[mode] = {k: v for k, v in compute_metrics(traj).items() if isinstance(v, float)}
print(json.dumps(out))
"""


def _run(env: dict[str, str]) -> dict[str, Any]:
    done = subprocess.run(
        [sys.executable, "-c", _RUN], env={**os.environ, **env}, capture_output=True, text=True,
        check=True, cwd=Path(__file__).parent,
    )  # fmt: skip
    return json.loads(done.stdout.splitlines()[-1])  # type: ignore[no-any-return]


def test_the_pure_path_runs_the_same_numbers() -> None:
    """HYBRIDNN_JIT=0: the same functions as Python; the paper's nominal-nn case, both modes."""
    pure, compiled = _run({"HYBRIDNN_JIT": "0"}), _run({})
    assert pure["compiled"] is False and compiled["compiled"] is True
    for mode in ("continuous", "sampled"):
        a, b = pure[mode], compiled[mode]
        assert a.keys() == b.keys() and len(a) > 5
        for key in a:
            if key == "wall_time":
                continue
            scale = max(abs(a[key]), abs(b[key]))
            assert abs(a[key] - b[key]) <= 1e-9 * scale + 1e-15, (mode, key, a[key], b[key])


def test_odd_arrays_from_a_user_compile_nothing_new() -> None:
    """A strided, read-only or float32 q (a user's own buffers) reaches the kernels as the
    contiguous float64 they were built for: no new version compiled mid-loop.
    """
    from hybridnn.scenarios.paper import build_case

    _, ctrl, _ = build_case("nn")
    q0 = np.array([-0.787, 1.574])
    ctrl.update(0.0, q0, np.zeros(2), [20.0])
    known = {k: len(k.signatures) for k in (kernels.hybrid_reference, kernels.hybrid_command)}
    strided = np.zeros(4)[::2] + q0
    frozen = q0.copy()
    frozen.flags.writeable = False
    for k, q in enumerate((strided, frozen, q0.astype(np.float32))):
        ctrl.update(1e-3 * (k + 1), q, np.zeros(2, dtype=np.float32), np.array([20.0]))
    assert {k: len(k.signatures) for k in known} == known


@pytest.mark.parametrize(
    ("force", "x", "expected"),
    [
        ([0.0, 0.0], [0.5, 0.0, 0.2], [1.0, 1.0]),  # 5 cm off plane 1, 20 cm off 2: armed
        ([9.95, 3.0], [0.55, 0.0, 0.2], [0.0, 1.0]),  # near Fd on 1: released; loading on 2
    ],
)
def test_touch_latch(force, x, expected) -> None:
    """The touch cap's latch: armed off a plane, released near Fd, kept while loading."""
    from hybridnn.control.shaping import touch_latch

    args = [
        np.array([0.0, 1.0]),  # armed before
        np.array([0.55, 0.0]),  # n . x_e: the planes x = 0.55 (n = x) and z = 0 (n = -z)
        np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
        np.array(x),
        np.array(force),
        np.array([10.0, 10.0]),
        np.array([0.1, 0.1]),  # release within 0.1 N of Fd
    ]
    _both(touch_latch, *args)
    touch_latch(*args)
    np.testing.assert_array_equal(args[0], expected)


def test_integrate_force_error() -> None:
    """The force integral follows K J r / (lambda k_i), stops while limited, stays bounded."""
    from hybridnn.control.shaping import integrate_force_error

    value = np.array([0.0, 0.1, 0.1995, 0.0])
    tracking = np.array([-100.0, 0.0, 2000.0, 500.0])  # K J r [N/s]
    rest = [np.full(4, 0.2), 1e-3, 25.0, 100.0]  # bound [N s], T [s], k_i, lambda [1/s]
    _both(integrate_force_error, value.copy(), tracking, *rest, False)
    integrate_force_error(value, tracking, *rest, False)
    # -T 100 / 100; 0.1 decaying at k_i; pushed past the bound; from 0 toward 500 / 2500
    np.testing.assert_allclose(value, [-1e-3, 0.1 - 2.5e-3, 0.2, 5e-3], rtol=1e-12)
    integrate_force_error(value, tracking, *rest, True)  # limited: no step
    np.testing.assert_allclose(value, [-1e-3, 0.0975, 0.2, 5e-3], rtol=1e-12)
    fixed = np.array([0.2])  # at K J r / (lambda k_i): it stays
    integrate_force_error(fixed, np.array([500.0]), np.full(1, 1.0), 1e-3, 25.0, 100.0, False)
    np.testing.assert_allclose(fixed, [0.2], rtol=1e-12)


def test_kernel_parameters_are_the_named_groups_fields() -> None:
    """The kernels take the named groups unpacked: their parameters are the fields, in order."""
    import inspect

    ref = list(inspect.signature(kernels.hybrid_reference.py_func).parameters)
    assert ref[5:11] == [f"fd_{f}" for f in references.Reference._fields] + [
        f"xd_{f}" for f in references.Reference._fields
    ]
    assert ref[15:27] == list(kernels.ReferenceGains._fields)
    cmd = list(inspect.signature(kernels.hybrid_command.py_func).parameters)
    assert cmd[8:11] == list(shaping.CommandBounds._fields)
    assert cmd[11:21] == list(network_kernels.NetworkKernel._fields)
