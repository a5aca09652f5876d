"""The network's arithmetic, compiled: the forward pass (Eq. 20-23) and the tuning law (Eq. 38).

[`Network`][hybridnn.control.network.Network] and the controller's step
([`hybrid_command`][hybridnn.control.kernels.hybrid_command]) call these; empty arrays stand for
"none" (no input scale, no output gain, a scalar learning rate).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hybridnn._jit import kernel, mm, mv

#: The tuning laws, as the kernels take them: the paper's Eq. (38), the sigma- and the
#: e-modification (their names are [`LAWS`][hybridnn.control.network.LAWS], in this order).
LAW_PAPER, LAW_SIGMA, LAW_E = 0, 1, 2


class NetworkKernel(NamedTuple):
    """What the command kernel takes of a network; empty arrays stand for none.

    Attributes:
        W: Output weights ``(N + 1, n_out)`` (empty: no network).
        V: Input weights ``(n_in + 1, N)``.
        scale_aug: The input scale with the bias entry, or empty.
        gamma: The output gain ``Gamma``, or empty.
        fw: The output layer's rate, a scalar (``Fw`` empty) ...
        Fw: ... or a matrix.
        gv: The input layer's rate, a scalar (``Gv`` empty) ...
        Gv: ... or a matrix.
        law: ``LAW_PAPER``, ``LAW_SIGMA`` or ``LAW_E``.
        kappa: The modification's leakage gain.
    """

    W: np.ndarray
    V: np.ndarray
    scale_aug: np.ndarray
    gamma: np.ndarray
    fw: float
    Fw: np.ndarray
    gv: float
    Gv: np.ndarray
    law: int
    kappa: float


@kernel
def euler_step(x: np.ndarray, dt: float, rate: np.ndarray) -> None:
    """``x += dt * rate`` in place (the weights' explicit Euler step)."""
    for i in range(x.size):
        x[i] += dt * rate[i]


@kernel
def frobenius(x: np.ndarray) -> float:
    """``sqrt(sum x_i^2)`` of a flat array (a weight matrix's Frobenius norm)."""
    total = 0.0
    for i in range(x.size):
        total += x[i] * x[i]
    return math.sqrt(total)


@kernel
def sigmoid(z: np.ndarray) -> np.ndarray:
    """``1 / (1 + exp(-z))`` (Eq. 20), overflow-safe."""
    return 0.5 * (1.0 + np.tanh(0.5 * z))


@kernel
def forward_pass(
    W: np.ndarray, V: np.ndarray, y_aug: np.ndarray, scale_aug: np.ndarray, gamma: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Gamma W^T sigma_aug, s * y_aug, sigma_aug)`` (Eq. 21); empty ``s``, ``Gamma``: none."""
    y = y_aug * scale_aug if scale_aug.size > 0 else y_aug.copy()
    sigma_aug = np.empty(V.shape[1] + 1)
    sigma_aug[0] = 1.0
    sigma_aug[1:] = sigmoid(mv(V.T, y))
    out = mv(W.T, sigma_aug)
    if gamma.size > 0:
        out = mv(gamma, out)
    return out, y, sigma_aug


@kernel
def tuning_rates(
    W: np.ndarray,
    V: np.ndarray,
    y_aug: np.ndarray,
    sigma_aug: np.ndarray,
    r: np.ndarray,
    gamma: np.ndarray,
    fw: float,
    Fw: np.ndarray,
    gv: float,
    Gv: np.ndarray,
    law: int,
    kappa: float,
) -> np.ndarray:
    """``W'`` then ``V'`` of Eq. (38), flat; ``Fw`` (``Gv``) empty: the scalar ``fw`` (``gv``).

    ``sigma'^T W Gamma r`` is formed without ``sigma'``: its first (bias) row is zero.
    ``law``: ``LAW_PAPER``, ``LAW_SIGMA`` or ``LAW_E``.
    """
    gW = np.outer(sigma_aug, r)  # sigma r^T
    if gamma.size > 0:
        r = mv(gamma, r)  # the input layer sees Gamma r (Gamma symmetric)
    hidden = sigma_aug[1:]
    back = hidden * (1.0 - hidden) * mv(W[1:], r)
    gV = np.outer(y_aug, back)  # y (sigma'^T W r)^T
    if law != LAW_PAPER and kappa > 0.0:
        k = kappa * (math.sqrt(r @ r) if law == LAW_E else 1.0)
        gW = gW + k * W
        gV = gV + k * V
    dW = -fw * gW if Fw.size == 0 else mm(-Fw, gW)
    dV = -gv * gV if Gv.size == 0 else mm(-Gv, gV)
    rate = np.empty(W.size + V.size)
    rate[: W.size] = dW.ravel()
    rate[W.size :] = dV.ravel()
    return rate


@kernel
def network_input(r: np.ndarray, force: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The controller's network input ``y_aug = [1, r, F, q, q']`` (Sec. 4, with the bias)."""
    nr, nf, nq = r.size, force.size, q.size
    y_aug = np.empty(1 + nr + nf + nq + v.size)
    y_aug[0] = 1.0
    y_aug[1 : 1 + nr] = r
    y_aug[1 + nr : 1 + nr + nf] = force
    y_aug[1 + nr + nf : 1 + nr + nf + nq] = q
    y_aug[1 + nr + nf + nq :] = v
    return y_aug
