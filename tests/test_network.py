"""The network (Eq. 19-23) and its tuning law (Eq. 38)."""

from __future__ import annotations

import numpy as np
import pytest

from hybridnn import ConfigurationError, ShapeError
from hybridnn.control.network import Network
from hybridnn.control.network_kernels import sigmoid


def test_shapes_and_zero_start() -> None:
    """The paper's network: 7 + 1 inputs, 5 + 1 hidden, 2 outputs, zero output at start."""
    net = Network(7, 2)
    assert net.V.shape == (8, 5) and net.W.shape == (6, 2)
    out = net.forward(np.arange(7.0))
    assert out.output.shape == (2,)
    np.testing.assert_allclose(out.output, 0.0)
    np.testing.assert_allclose(out.hidden, 0.5)


def test_sigma_prime_against_finite_differences() -> None:
    """Sigma' (the (N+1) x N Jacobian of [1, sigmoid(z)]) equals central differences."""
    rng = np.random.default_rng(5)
    z = rng.normal(size=5)
    h = 1e-6
    jac = Network.hidden_jacobian(sigmoid(z))
    fd = np.zeros((6, 5))
    for j in range(5):
        e = np.zeros(5)
        e[j] = h
        fd[:, j] = (np.r_[1.0, sigmoid(z + e)] - np.r_[1.0, sigmoid(z - e)]) / (2 * h)
    np.testing.assert_allclose(jac, fd, atol=1e-9)


def test_tuning_law_cancels_lyapunov_cross_terms() -> None:
    """With W~ = W* - W_hat: tr(W~^T Fw^-1 W~') = r^T W~^T sigma, as Eq. (43)-(44) need."""
    rng = np.random.default_rng(6)
    net = Network(7, 2, Fw=np.diag(rng.uniform(1, 5, 6)), Gv=50.0, init_scale=0.3)
    net.W = rng.normal(size=(6, 2))
    y, r = rng.normal(size=7), rng.normal(size=2)
    out = net.forward(y)
    dW, dV = net.rates(out, r)
    W_err = rng.normal(size=(6, 2))
    lhs = np.trace(W_err.T @ np.linalg.inv(net.Fw) @ (-dW))  # W~' = -W_hat'
    assert lhs == pytest.approx(r @ W_err.T @ out.sigma_aug, rel=1e-10)
    V_err = rng.normal(size=(8, 5))
    lhs_v = np.trace(V_err.T @ np.linalg.inv(net.Gv) @ (-dV))
    sp = Network.hidden_jacobian(out.hidden)
    assert lhs_v == pytest.approx(r @ net.W.T @ sp @ V_err.T @ out.y_aug, rel=1e-10)


def test_update_reduces_output_along_r() -> None:
    """A step of Eq. (38) moves the output against r (h_hat decreases when r > 0)."""
    net = Network(3, 2)
    y, r = np.array([0.1, -0.2, 0.3]), np.array([1.0, 0.5])
    out = net.forward(y)
    net.advance(net.flat_rates(*net.rates(out, r)), 1e-3)
    assert net.forward(y).output @ r < 0


def test_seeded_random_start_is_reproducible() -> None:
    """init_scale > 0 draws V from the seed; two networks with one seed agree."""
    a, b = Network(7, 2, init_scale=0.1, seed=3), Network(7, 2, init_scale=0.1, seed=3)
    np.testing.assert_array_equal(a.V, b.V)
    assert np.abs(a.V).max() > 0


def test_bad_settings() -> None:
    """Non-positive rates, sizes and wrong weight shapes are refused."""
    with pytest.raises(ConfigurationError, match="Fw must be finite and > 0"):
        Network(7, 2, Fw=-1.0)
    with pytest.raises(ConfigurationError, match="hidden must be a positive integer"):
        Network(7, 2, hidden=0)
    with pytest.raises(ShapeError, match="expected y of shape"):
        Network(7, 2).forward(np.zeros(6))
    with pytest.raises(ShapeError, match="expected W"):
        Network(7, 2).set_weights(np.zeros((5, 2)), np.zeros((8, 5)))


def test_output_gain_law_cancels_lyapunov_cross_terms() -> None:
    """With h_hat = Gamma W^T sigma: tr(W~^T Fw^-1 W~' Gamma) = r^T Gamma W~^T sigma (and V)."""
    rng = np.random.default_rng(10)
    A = rng.normal(size=(2, 2))
    gamma = A @ A.T + np.eye(2)
    net = Network(7, 2, Fw=30.0, Gv=5.0, init_scale=0.3, output_gain=gamma)
    net.W = rng.normal(size=(6, 2))
    y, r = rng.normal(size=7), rng.normal(size=2)
    out = net.forward(y)
    np.testing.assert_allclose(out.output, gamma @ net.W.T @ out.sigma_aug)
    dW, dV = net.rates(out, r)
    W_err = rng.normal(size=(6, 2))
    lhs = np.trace(W_err.T @ np.linalg.inv(net.Fw) @ (-dW) @ gamma)
    assert lhs == pytest.approx(r @ gamma @ W_err.T @ out.sigma_aug, rel=1e-10)
    V_err = rng.normal(size=(8, 5))
    lhs_v = np.trace(V_err.T @ np.linalg.inv(net.Gv) @ (-dV))
    sp = Network.hidden_jacobian(out.hidden)
    assert lhs_v == pytest.approx(r @ gamma @ net.W.T @ sp @ V_err.T @ out.y_aug, rel=1e-10)


def test_input_scale_feeds_the_scaled_input() -> None:
    """The network sees s * y: its output equals an unscaled network's at s * y."""
    rng = np.random.default_rng(3)
    scale = rng.uniform(0.1, 2.0, 7)
    scaled = Network(7, 2, init_scale=0.4, seed=1, input_scale=scale)
    plain = Network(7, 2, init_scale=0.4, seed=1)
    W = rng.normal(size=(6, 2))
    scaled.W, plain.W = W, W
    y = rng.normal(size=7)
    np.testing.assert_allclose(scaled.forward(y).output, plain.forward(scale * y).output)
    np.testing.assert_allclose(scaled.forward(y).y_aug[1:], scale * y)
    with pytest.raises(ConfigurationError, match="input_scale must be > 0"):
        Network(7, 2, input_scale=[1.0] * 6 + [0.0])
