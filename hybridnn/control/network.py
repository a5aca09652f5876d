"""The two-layer sigmoid network of Sec. 3 and its online tuning law (Eq. 38).

``h_hat = W^T sigma(V^T y)`` (Eq. 21, 23) with both layers bias-augmented:
``y_aug = [1, y]`` and ``sigma_aug = [1, sigmoid(V^T y_aug)]``. ``V`` is
``(n_in + 1, N)``, ``W`` is ``(N + 1, n_out)``.

Tuning (Eq. 38), with the sign that makes ``L' = -r^T Kd r`` (Eq. 45) for
``r = q' - qr'``: ``W' = -Fw sigma_aug r^T`` and ``V' = -Gv y_aug (sigma'^T W r)^T``,
``sigma'`` being the ``(N + 1, N)`` Jacobian of ``sigma_aug`` (first row zero).

The paper's law has no term that pulls the weights back when the disturbance ``w`` of
Eq. (36) is not zero. Robust options (Lewis, Jagannathan and Yesildirek, "Neural
Network Control of Robot Manipulators and Nonlinear Systems", 1999):

- ``law="sigma"`` (sigma-modification): ``W' = -Fw (sigma r^T + kappa W)``, same for V;
- ``law="e"`` (e-modification): ``W' = -Fw (sigma r^T + kappa |r| W)``, same for V;
- ``max_norm``: after each step, a weight matrix whose Frobenius norm exceeds the bound
  is scaled back onto it (projection onto a ball).

An optional constant SPD output gain ``Gamma`` (``output_gain``) makes the estimate
``h_hat = Gamma W^T sigma``. With the Lyapunov function
``L = r^T M r / 2 + tr(W~^T Fw^-1 W~ Gamma) / 2 + tr(V~^T Gv^-1 V~) / 2`` the cross terms
of Eq. (45) cancel for ``W' = -Fw sigma r^T`` (the paper's law, unchanged) and
``V' = -Gv y (sigma'^T W Gamma r)^T``. The output layer's learning loop then obeys
``M r'' ~ -Gamma Fw |sigma|^2 r``: with ``Gamma = M(q0)`` it runs at the rate
``sqrt(Fw |sigma|^2)`` on light and heavy joints alike, which a sampled (1 kHz, Euler)
implementation needs; with ``Gamma = I`` the lightest joint sets the largest stable ``Fw``.

An optional input scale ``s`` (``input_scale``) feeds the network ``s * y`` (elementwise),
so that inputs of different units (a 20 N force beside joint angles of 1 rad) reach the
sigmoids at comparable sizes.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from hybridnn._checks import gain_matrix, positive, vector
from hybridnn.control.network_kernels import (
    LAW_E,
    LAW_PAPER,
    LAW_SIGMA,
    NetworkKernel,
    euler_step,
    forward_pass,
    frobenius,
    tuning_rates,
)
from hybridnn.exceptions import ConfigurationError, ShapeError

#: The hidden units of a network unless told (the paper's five).
HIDDEN_UNITS = 5

#: Tuning laws: the paper's Eq. (38), sigma-modification, e-modification (the kernels'
#: ``LAW_PAPER``, ``LAW_SIGMA``, ``LAW_E``, in this order).
LAWS = ("paper", "sigma", "e")
_LAW_CODES = dict(zip(LAWS, (LAW_PAPER, LAW_SIGMA, LAW_E), strict=True))


def _scalar_of(mat: np.ndarray) -> float | None:
    """``c`` if ``mat == c I``, else None."""
    c = float(mat[0, 0])
    return c if np.array_equal(mat, c * np.eye(mat.shape[0])) else None


_EMPTY, _EMPTY2 = np.zeros(0), np.zeros((0, 0))
#: The kernels' view of no network (empty weights).
NO_NETWORK = NetworkKernel(
    _EMPTY2, _EMPTY2, _EMPTY, _EMPTY2, 0.0, _EMPTY2, 0.0, _EMPTY2, LAW_PAPER, 0.0
)


class NetworkOutput(NamedTuple):
    """One forward pass: the output and what the tuning law needs of it."""

    output: np.ndarray
    y_aug: np.ndarray
    hidden: np.ndarray  # sigmoid(V^T y_aug), (N,)
    sigma_aug: np.ndarray  # [1, hidden], (N + 1,)


class Network:
    """Two-layer sigmoid network tuned online by Eq. (38).

    Attributes:
        Fw: Output learning rate ``(N + 1, N + 1)``.
        Gv: Input learning rate ``(n_in + 1, n_in + 1)``.
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int,
        hidden: int = HIDDEN_UNITS,
        Fw: npt.ArrayLike = 100.0,
        Gv: npt.ArrayLike = 100.0,
        *,
        init_scale: float = 0.0,
        seed: int | None = 0,
        law: str = "paper",
        kappa: float = 0.0,
        max_norm: float | None = None,
        output_gain: npt.ArrayLike | None = None,
        input_scale: npt.ArrayLike | None = None,
    ) -> None:
        """Create the network with zero output weights.

        Args:
            n_inputs: Size of ``y`` (without the bias).
            n_outputs: Size of the output (the number of joints).
            hidden: Number of hidden units ``N``.
            Fw: Output learning rate: a scalar, a diagonal or an SPD matrix.
            Gv: Input learning rate, same forms.
            init_scale: Standard deviation of the initial input weights ``V``;
                0 (the paper's choice) starts every weight at zero.
            seed: Seed of the initial weights.
            law: ``"paper"`` (Eq. 38), ``"sigma"`` or ``"e"`` modification.
            kappa: Leakage gain of the sigma- or e-modification.
            max_norm: Bound on each weight matrix's Frobenius norm (None: no bound).
            output_gain: Constant SPD ``Gamma`` (n_out x n_out) of ``h_hat = Gamma W^T
                sigma``; None for the paper's ``Gamma = I``.
            input_scale: Positive factors ``s`` (one per input, or a scalar): the network
                sees ``s * y``; None for the paper's raw ``y``.

        Raises:
            ConfigurationError: for non-positive sizes or learning rates, an unknown law.
        """
        if law not in LAWS:
            raise ConfigurationError(f"unknown tuning law {law!r}; valid: {', '.join(LAWS)}")
        self.law = law
        self.kappa = positive(kappa, "kappa", allow_zero=True)
        self.max_norm = None if max_norm is None else positive(max_norm, "max_norm")
        self.output_gain = (
            None if output_gain is None else gain_matrix(output_gain, int(n_outputs), "output_gain")
        )
        for name, value in (("n_inputs", n_inputs), ("n_outputs", n_outputs), ("hidden", hidden)):
            if int(value) != value or value < 1:
                raise ConfigurationError(
                    f"{name} must be a positive integer, got {value!r}", param=name
                )
        self.n_inputs, self.n_outputs, self.hidden = int(n_inputs), int(n_outputs), int(hidden)
        self.input_scale: np.ndarray | None = None
        scale_aug = _EMPTY  # the input scale with the bias entry's 1 (empty: none)
        if input_scale is not None:
            scale = np.broadcast_to(np.asarray(input_scale, dtype=float), (self.n_inputs,))
            if not np.all(np.isfinite(scale)) or np.any(scale <= 0):
                raise ConfigurationError(
                    f"input_scale must be > 0, got {input_scale!r}", param="input_scale"
                )
            self.input_scale = scale.copy()
            scale_aug = np.concatenate([[1.0], scale])
        self.Fw = gain_matrix(Fw, self.hidden + 1, "Fw")
        self.Gv = gain_matrix(Gv, self.n_inputs + 1, "Gv")
        # The kernels' view of the settings: empty arrays stand for "none". Isotropic
        # rates (the paper's 100 I) go as scalars, their matrix empty: same law, less work.
        fw, gv = _scalar_of(self.Fw), _scalar_of(self.Gv)
        self._kernel_gains = (
            scale_aug,
            _EMPTY2 if self.output_gain is None else self.output_gain,
            0.0 if fw is None else fw,
            self.Fw if fw is None else _EMPTY2,
            0.0 if gv is None else gv,
            self.Gv if gv is None else _EMPTY2,
            _LAW_CODES[law],
            self.kappa,
        )
        self.init_scale = positive(init_scale, "init_scale", allow_zero=True)
        self.seed = seed
        self._start_bias = np.zeros(self.n_outputs)
        self.reset()

    def start_at(self, output: npt.ArrayLike) -> None:
        """Start (now and after every `reset`) with this output [N m] at any input.

        The bias row of ``W`` (the weights of ``sigma_aug``'s constant 1) is set to
        ``Gamma^-1 output``, the other rows of ``W`` stay zero, so ``h_hat = output``
        whatever ``V`` is. A controller starts its network at the torque that holds the arm
        (less its model's share), so the first command does not drop the arm while the
        network has learned nothing; the tuning law (Eq. 38) moves the bias as any weight.

        Raises:
            ShapeError: for an output of the wrong size or with NaN.
        """
        out = vector(output, self.n_outputs, "output")
        gain = self.output_gain
        self._start_bias = out if gain is None else np.linalg.solve(gain, out)
        self.reset()

    @property
    def start_output(self) -> np.ndarray:
        """The output the network starts at (`start_at`; zero by default) [N m]."""
        gain = self.output_gain
        return self._start_bias.copy() if gain is None else gain @ self._start_bias

    def reset(self) -> None:
        """Back to the initial weights (``W`` zero but its start bias; zero or random ``V``)."""
        rng = np.random.default_rng(self.seed)
        nW = (self.hidden + 1) * self.n_outputs
        # One flat buffer holds the weights (the adaptive state); W and V are views of it,
        # kept for the network's life (a controller's kernels hold them).
        if not hasattr(self, "_theta"):
            self._theta = np.zeros(nW + (self.n_inputs + 1) * self.hidden)
            self._W = self._theta[:nW].reshape(self.hidden + 1, self.n_outputs)
            self._V = self._theta[nW:].reshape(self.n_inputs + 1, self.hidden)
            self._warm: np.ndarray | None = None
        if self._warm is not None:  # a warm start: the weights a previous run learned
            self._theta[:] = self._warm
            return
        self._W[:] = 0.0
        self._W[0] = self._start_bias
        self._V[:] = self.init_scale * rng.standard_normal((self.n_inputs + 1, self.hidden))

    @property
    def W(self) -> np.ndarray:
        """Output weights ``(N + 1, n_out)`` (a view of the weight vector)."""
        return self._W

    @W.setter
    def W(self, value: npt.ArrayLike) -> None:
        self._W[:] = value

    @property
    def V(self) -> np.ndarray:
        """Input weights ``(n_in + 1, N)`` (a view of the weight vector)."""
        return self._V

    @V.setter
    def V(self, value: npt.ArrayLike) -> None:
        self._V[:] = value

    def set_weights(self, W: npt.ArrayLike, V: npt.ArrayLike) -> None:
        """Replace the weights (checked shapes).

        Raises:
            ShapeError: for weights of the wrong shapes.
        """
        W, V = np.asarray(W, dtype=float), np.asarray(V, dtype=float)
        if W.shape != self.W.shape or V.shape != self.V.shape:
            raise ShapeError(
                f"expected W {self.W.shape} and V {self.V.shape}, got {W.shape} and {V.shape}"
            )
        self._W[:], self._V[:] = W, V

    def learned(self) -> dict[str, Any]:
        """The weights and the shape they fit, JSON-able (what ``weights.json`` holds)."""
        return {
            "n_inputs": self.n_inputs,
            "hidden": self.hidden,
            "n_outputs": self.n_outputs,
            "W": self._W.tolist(),
            "V": self._V.tolist(),
        }

    def warm_start(self, learned: dict[str, Any]) -> None:
        """Start (now and after every reset) from weights a run learned ([`learned`][]).

        Raises:
            ConfigurationError: naming the mismatch, for weights of another network shape.
        """
        mine = {"n_inputs": self.n_inputs, "hidden": self.hidden, "n_outputs": self.n_outputs}
        theirs = {k: learned.get(k) for k in mine}
        if theirs != mine:
            diff = ", ".join(
                f"{k} {theirs[k]} (this network: {v})" for k, v in mine.items() if theirs[k] != v
            )
            raise ConfigurationError(f"the weights are of another network: {diff}", param="weights")
        W = np.asarray(learned["W"], dtype=float)
        V = np.asarray(learned["V"], dtype=float)
        if (
            W.shape != self._W.shape
            or V.shape != self._V.shape
            or not (np.isfinite(W).all() and np.isfinite(V).all())
        ):
            raise ConfigurationError(
                f"the weights' arrays are not W {self._W.shape} and V {self._V.shape} of "
                "finite numbers",
                param="weights",
            )
        self._warm = np.concatenate([W.ravel(), V.ravel()])
        self.reset()

    def forward(self, y: npt.ArrayLike) -> NetworkOutput:
        """``W^T sigma(V^T y)`` (Eq. 21) with bias-augmented input and hidden layer."""
        y = vector(y, self.n_inputs, "y")
        return self._forward(y)

    def _forward(self, y: np.ndarray) -> NetworkOutput:
        y_aug = np.empty(self.n_inputs + 1)
        y_aug[0] = 1.0
        y_aug[1:] = y
        return self.forward_augmented(y_aug)

    def forward_augmented(self, y_aug: np.ndarray) -> NetworkOutput:
        """The forward pass for an input that already carries its bias entry ``1``.

        The input scale, if any, is applied here: ``y_aug`` is the unscaled input.
        """
        y_aug = np.ascontiguousarray(y_aug, dtype=float)
        out, y_scaled, sigma_aug = forward_pass(self._W, self._V, y_aug, *self._kernel_gains[:2])
        return NetworkOutput(out, y_scaled, sigma_aug[1:], sigma_aug)

    @staticmethod
    def hidden_jacobian(hidden: np.ndarray) -> np.ndarray:
        """``sigma'``: the ``(N + 1, N)`` Jacobian of ``sigma_aug`` w.r.t. ``V^T y_aug``."""
        return np.vstack([np.zeros(hidden.size), np.diag(hidden * (1.0 - hidden))])

    def rates(self, out: NetworkOutput, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Weight rates ``(W', V')`` of the tuning law, Eq. (38).

        Args:
            out: The forward pass at the current input.
            r: Filtered error ``r = q' - qr'`` (Eq. 49), ``(n_out,)``.

        Returns:
            ``W'`` and ``V'``: views of one vector in
            [`get_state`][hybridnn.control.network.Network.get_state]'s layout
            ([`flat_rates`][hybridnn.control.network.Network.flat_rates] gives it back without a
            copy).
        """
        rate = tuning_rates(
            self._W,
            self._V,
            out.y_aug,
            out.sigma_aug,
            np.ascontiguousarray(r, dtype=float),
            *self._kernel_gains[1:],
        )
        nW = self._W.size
        return rate[:nW].reshape(self._W.shape), rate[nW:].reshape(self._V.shape)

    @property
    def kernel_settings(self) -> NetworkKernel:
        """The network as the kernels take it (an isotropic rate as its scalar, ``Fw`` empty).

        Made once: the weights it holds are views that every change writes into.
        """
        kernel: NetworkKernel | None = getattr(self, "_kernel", None)
        if kernel is None:
            kernel = self._kernel = NetworkKernel(self._W, self._V, *self._kernel_gains)
        return kernel

    @property
    def size(self) -> int:
        """Number of weights: ``W`` then ``V`` in `get_state`."""
        return int(self._theta.size)

    def get_state(self) -> np.ndarray:
        """The weights as one flat vector: ``W`` (row-major), then ``V``."""
        return self._theta.copy()

    def set_state(self, state: np.ndarray) -> None:
        """Set the weights from a flat vector of `get_state`'s layout (no bound applied).

        Raises:
            ShapeError: for a vector of the wrong size.
        """
        state = np.asarray(state, dtype=float)
        if state.shape != (self.size,):
            raise ShapeError(f"expected {self.size} weights, got shape {state.shape}")
        self._theta[:] = state

    def flat_rates(self, dW: np.ndarray, dV: np.ndarray) -> np.ndarray:
        """Weight rates in `get_state`'s layout (no copy for `rates`' own)."""
        base = dW.base
        if base is not None and base is dV.base and base.shape == self._theta.shape:
            return base
        return np.concatenate([dW.ravel(), dV.ravel()])

    def advance(self, rate: np.ndarray, dt: float) -> None:
        """Explicit Euler step of the weights over ``dt`` [s], then the norm bound.

        Args:
            rate: Weight rates in [`get_state`][hybridnn.control.network.Network.get_state]'s layout
                ([`flat_rates`][hybridnn.control.network.Network.flat_rates]).
            dt: Step [s].
        """
        euler_step(self._theta, dt, np.ascontiguousarray(rate, dtype=float))
        self.project()

    def project(self) -> None:
        """Scale a weight matrix back onto the ball ``|.|_F <= max_norm`` (if set)."""
        if self.max_norm is None:
            return
        for M in (self.W, self.V):
            norm = float(np.linalg.norm(M))
            if norm > self.max_norm:
                M *= self.max_norm / norm

    @property
    def norms(self) -> tuple[float, float]:
        """Frobenius norms ``(|W|, |V|)``."""
        nW = self._W.size
        return frobenius(self._theta[:nW]), frobenius(self._theta[nW:])
