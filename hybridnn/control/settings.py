"""The hybrid controller's settings: one validated, immutable object for both of its paths.

[`HybridController`][hybridnn.control.hybrid.HybridController] resolves its constructor's
arguments (the derived gains, the URDF's limits, the surface's projectors) into one
[`ControllerSettings`][]; its NumPy reference path and the compiled core
([`hybridnn.core.controller`][]) are both built from that object, field by field, and
[`HybridController.configure`][hybridnn.control.hybrid.HybridController.configure] makes a
new one to change a setting afterwards (both paths rebuilt from it). The core's settings
struct has the same fields, by name (``tests/test_settings.py`` holds each field to what
the core reports and computes).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hybridnn.exceptions import ConfigurationError

_NONE = np.zeros(0)
_NO_MATRIX = np.zeros((0, 0))


def _frozen(value: Any, shape: tuple[int, ...] | None, name: str, empty: bool) -> np.ndarray:
    """A read-only float copy of ``value`` of ``shape`` (or empty, where allowed), finite."""
    a = np.array(value, dtype=float)
    if empty and a.size == 0:
        a = np.zeros((0,) * max(a.ndim, 1))
    elif shape is not None and a.shape != shape:
        raise ConfigurationError(f"{name} must have shape {shape}, got {a.shape}", param=name)
    if not np.all(np.isfinite(a)):
        raise ConfigurationError(f"{name} must be finite", param=name)
    a.setflags(write=False)
    return a


def _number(value: Any, name: str, low: float, strict: bool) -> float:
    """``value`` as a finite float ``> low`` (``strict``) or ``>= low``."""
    x = float(value)
    if not math.isfinite(x) or x < low or (strict and x == low):
        bound = f"> {low:g}" if strict else f">= {low:g}"
        raise ConfigurationError(f"{name} must be finite and {bound}, got {value!r}", param=name)
    return x


@dataclass(frozen=True, eq=False)
class ControllerSettings:
    """What one step of the hybrid controller computes with, resolved (no words, no defaults).

    Empty arrays stand for "none". ``p`` force directions, task rows ``m``, ``nv`` joints,
    ``nq`` configuration entries. Checked and frozen on construction (arrays read-only).

    Attributes:
        K: The stiffness ``(p, m)`` [N/m] (Assumption 2).
        K_plus: ``K+ = K^T (K K^T)^-1`` ``(m, p)`` (Eq. 10).
        K_minus: ``K- = I - K+ K`` ``(m, m)`` (Eq. 12).
        K_plus_rate: ``d(K+)/dt`` ``(m, p)`` where the normal moves, or empty (planes).
        K_minus_rate: ``d(K-)/dt`` ``(m, m)``, or empty.
        normals: The force directions in task space ``(p, m)``.
        lam: ``lambda`` of Eq. (25) [1/s].
        threshold: The damped ``J+``'s threshold [m/rad] (0: never damped).
        max_damping: Its largest damping ``mu``.
        offsets: ``n_i . x_e,i`` of each plane ``(p,)`` [m], or empty: no touch cap.
        touch_speed: The touch cap's speed [m/s] (0 without a cap).
        braking: The touch cap's deceleration [m/s^2].
        release: The force error where the loading's cap lets go ``(p,)`` [N].
        ki: ``k_i`` of the force integral [1/s] (0: none).
        band: The force integral's former engage band ``(p,)`` [N] (the law that follows
            ``K J r / lambda`` uses none), or empty (no integral).
        bound: Its bound on ``|I|`` ``(p,)`` [N s], or empty.
        Kd: ``Kd`` of Eq. (28) ``(nv, nv)`` [N m s/rad].
        torque_limit: ``|tau| <= torque_limit`` ``(nv,)`` [N m], or empty: none.
        torque_rate_limit: ``|tau - tau_prev| / period <= torque_rate_limit`` ``(nv,)``
            [N m/s], or empty: none (sampled steps only).
        period: The control period [s].
        orientation: The constant desired rotation ``(3, 3)`` of a pose task, or empty (a
            position task, or one whose desired rotation moves: given at each call).
        posture_gain: ``k`` of the null-space posture ``qd' = -k (q - q_rest)`` [1/s].
        rest: ``q_rest`` ``(nq,)`` [rad].
        joint_damping: The model's viscous joint friction ``(nv,)`` [N m s/rad], or empty.
        joint_coulomb: Its Coulomb joint friction ``(nv,)`` [N m], or empty.
        joint_slip: The Coulomb friction's slip speed [rad/s].
        wrench_feedforward: Whether a measured wrench gives ``tau_e = J^T w`` (else
            ``J^T (n F)``).

    Raises:
        ConfigurationError: for a shape that does not fit the others, a non-finite entry,
            a gain or limit out of its range (named).
    """

    K: np.ndarray
    K_plus: np.ndarray
    K_minus: np.ndarray
    normals: np.ndarray
    lam: float
    Kd: np.ndarray
    period: float
    rest: np.ndarray
    K_plus_rate: np.ndarray = field(default_factory=lambda: _NO_MATRIX)
    K_minus_rate: np.ndarray = field(default_factory=lambda: _NO_MATRIX)
    threshold: float = 0.0
    max_damping: float = 0.0
    offsets: np.ndarray = field(default_factory=lambda: _NONE)
    touch_speed: float = 0.0
    braking: float = 1.0
    release: np.ndarray = field(default_factory=lambda: _NONE)
    ki: float = 0.0
    band: np.ndarray = field(default_factory=lambda: _NONE)
    bound: np.ndarray = field(default_factory=lambda: _NONE)
    torque_limit: np.ndarray = field(default_factory=lambda: _NONE)
    torque_rate_limit: np.ndarray = field(default_factory=lambda: _NONE)
    orientation: np.ndarray = field(default_factory=lambda: _NO_MATRIX)
    posture_gain: float = 0.0
    joint_damping: np.ndarray = field(default_factory=lambda: _NONE)
    joint_coulomb: np.ndarray = field(default_factory=lambda: _NONE)
    joint_slip: float = 1.0
    wrench_feedforward: bool = True

    def __post_init__(self) -> None:
        """Check every field against the others' sizes; freeze the arrays."""
        put = object.__setattr__
        K = _frozen(self.K, None, "K", False)
        if K.ndim != 2 or K.shape[0] > K.shape[1] or K.shape[0] < 1:
            raise ConfigurationError(f"K must be (p, m) with p <= m, got {K.shape}", param="K")
        p, m = K.shape
        Kd = _frozen(self.Kd, None, "Kd", False)
        if Kd.ndim != 2 or Kd.shape[0] != Kd.shape[1]:
            raise ConfigurationError(f"Kd must be square, got {Kd.shape}", param="Kd")
        nv = Kd.shape[0]
        put(self, "K", K)
        put(self, "Kd", Kd)
        for name, shape, empty in _SHAPES:
            size = {"p": p, "m": m, "nv": nv, "3": 3}
            wanted = None if shape is None else tuple(size[s] for s in shape)
            put(self, name, _frozen(getattr(self, name), wanted, name, empty))
        for name, low, strict in _NUMBERS:
            put(self, name, _number(getattr(self, name), name, low, strict))
        put(self, "wrench_feedforward", bool(self.wrench_feedforward))
        self._check_presence(p)

    def _check_presence(self, p: int) -> None:
        """What goes together: a cap with its offsets, an integral with its band and bound."""
        if self.offsets.size and self.touch_speed <= 0.0:
            raise ConfigurationError("a touch cap needs touch_speed > 0", param="touch_speed")
        if (self.ki > 0.0) != (self.band.size > 0) or self.band.size != self.bound.size:
            raise ConfigurationError(
                f"ki > 0 goes with band and bound ({p} each), ki = 0 with none", param="ki"
            )
        if self.release.size not in (0, p):
            raise ConfigurationError(f"release must have {p} entries", param="release")
        if np.any(self.torque_limit <= 0.0) or np.any(self.torque_rate_limit <= 0.0):
            raise ConfigurationError("torque limits must be > 0", param="torque_limit")
        if self.K_plus_rate.size != 0 and self.K_minus_rate.size == 0:
            raise ConfigurationError("K_plus_rate goes with K_minus_rate", param="K_minus_rate")

    @property
    def p(self) -> int:
        """The force directions."""
        return int(self.K.shape[0])

    @property
    def m(self) -> int:
        """The task's rows."""
        return int(self.K.shape[1])

    @property
    def nv(self) -> int:
        """The joints (velocity entries)."""
        return int(self.Kd.shape[0])

    def replace(self, **changes: Any) -> ControllerSettings:
        """A new, checked object with ``changes`` (field names) put in.

        Raises:
            ConfigurationError: for a name that is no field (the fields listed), or a
                value the checks refuse.
        """
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise ConfigurationError(
                f"no controller setting {unknown[0]!r}; the settings: {', '.join(sorted(names))}",
                param=unknown[0],
            )
        return dataclasses.replace(self, **changes)

    def __eq__(self, other: object) -> bool:
        """Field by field (arrays by value)."""
        if not isinstance(other, ControllerSettings):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name))
            for f in dataclasses.fields(self)
        )

    __hash__ = None  # type: ignore[assignment]


#: The array fields' shapes (letters: the sizes of ``K`` and ``Kd``; None: any) and
#: whether they may be empty (none).
_SHAPES: tuple[tuple[str, tuple[str, ...] | None, bool], ...] = (
    ("K_plus", ("m", "p"), False),
    ("K_minus", ("m", "m"), False),
    ("K_plus_rate", ("m", "p"), True),
    ("K_minus_rate", ("m", "m"), True),
    ("normals", ("p", "m"), False),
    ("offsets", ("p",), True),
    ("release", ("p",), True),
    ("band", ("p",), True),
    ("bound", ("p",), True),
    ("torque_limit", ("nv",), True),
    ("torque_rate_limit", ("nv",), True),
    ("orientation", ("3", "3"), True),
    ("rest", None, False),
    ("joint_damping", ("nv",), True),
    ("joint_coulomb", ("nv",), True),
)
#: The number fields: their lower bound and whether it is excluded.
_NUMBERS: tuple[tuple[str, float, bool], ...] = (
    ("lam", 0.0, True),
    ("period", 0.0, True),
    ("threshold", 0.0, False),
    ("max_damping", 0.0, False),
    ("touch_speed", 0.0, False),
    ("braking", 0.0, True),
    ("ki", 0.0, False),
    ("posture_gain", 0.0, False),
    ("joint_slip", 0.0, True),
)
