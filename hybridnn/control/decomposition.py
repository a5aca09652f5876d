"""The decomposition of Sec. 2.2 and the reference motion of Sec. 4.

- [`task_projection`][]: ``J+ = J^T (J J^T)^-1`` (Eq. 9), ``J- = I - J+ J`` (Eq. 11)
  and their exact time derivatives; damped near singularities.
- [`force_projectors`][]: ``K+ = K^T (K K^T)^-1`` (Eq. 10), ``K- = I - K+ K`` (Eq. 12).
- [`reference_rates`][]: ``qr' = J+ (K+ v_f + K- v_x) + J- qd'`` (Eq. 24 with 48-49)
  and its exact derivative ``qr''``; the filtered error is ``r = q' - qr'`` (Eq. 49).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridnn._checks import positive
from hybridnn._jit import kernel, mm, mv


@dataclass(slots=True)
class TaskProjection:
    """``J+``, ``J-`` and their time derivatives at one state.

    Attributes:
        Jp: ``J+``, ``(n, m)``.
        Jm: ``J-``, ``(n, n)``, projector onto the null space of ``J`` (zero if n = m).
        Jp_dot: ``d(J+)/dt``, ``(n, m)``.
        Jm_dot: ``d(J-)/dt``, ``(n, n)``.
        condition: Condition number of ``J`` (ratio of extreme singular values).
        damping: Damping ``mu`` used in ``(J J^T + mu^2 I)^-1`` (0 when well conditioned).
    """

    Jp: np.ndarray
    Jm: np.ndarray
    Jp_dot: np.ndarray
    Jm_dot: np.ndarray
    condition: float
    damping: float


@dataclass(frozen=True)
class Damping:
    """Damped least squares near singularities (Nakamura and Hanafusa; Chiaverini).

    With ``s`` the smallest singular value of ``J``, the damping is
    ``mu^2 = max_damping^2 (1 - (s / threshold)^2)`` below ``threshold`` and zero above
    it, so the undamped Eq. (9) holds wherever ``J`` is well conditioned. ``d(mu)/dt``
    is neglected in ``d(J+)/dt``: it is zero away from singularities.

    Attributes:
        threshold: Smallest singular value [m/rad] below which damping starts.
        max_damping: ``mu`` at a singularity.
    """

    threshold: float = 0.02
    max_damping: float = 0.02

    def __post_init__(self) -> None:
        positive(self.threshold, "threshold", allow_zero=True)
        positive(self.max_damping, "max_damping", allow_zero=True)

    def mu2(self, smallest_singular_value: float) -> float:
        """The squared damping for a given smallest singular value."""
        return float(damping_squared(smallest_singular_value, self.threshold, self.max_damping))


def task_projection(
    J: np.ndarray, Jdot: np.ndarray, damping: Damping | None = None
) -> TaskProjection:
    """``J+``, ``J-`` (Eq. 9, 11) and their time derivatives.

    ``d(J+)/dt = J'^T A - J^T A (J' J^T + J J'^T) A`` with ``A = (J J^T + mu^2 I)^-1``,
    and ``d(J-)/dt = -(d(J+)/dt J + J+ J')``.

    Args:
        J: Task Jacobian ``(m, n)``, ``m <= n``.
        Jdot: Its time derivative.
        damping: Damping rule; the default [`Damping`][] if omitted.
    """
    damping = damping or _DEFAULT_DAMPING
    J = np.ascontiguousarray(J, dtype=float)
    Jdot = np.ascontiguousarray(Jdot, dtype=float)
    return TaskProjection(*projection(J, Jdot, damping.threshold, damping.max_damping))


@kernel
def damping_squared(smallest: float, threshold: float, max_damping: float) -> float:
    """``mu^2`` of [`Damping`][] for the smallest singular value of ``J``."""
    if smallest >= threshold or threshold == 0.0:
        return 0.0
    return max_damping**2 * (1.0 - (smallest / threshold) ** 2)


@kernel
def projection(
    J: np.ndarray, Jdot: np.ndarray, threshold: float, max_damping: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]:
    """The arithmetic of [`task_projection`][]: ``(J+, J-, d(J+)/dt, d(J-)/dt, cond, mu)``.

    One symmetric eigendecomposition of ``J J^T`` gives the conditioning and
    ``A = (J J^T + mu^2 I)^-1``; a square undamped ``J`` has ``J+ = J^-1``,
    ``d(J^-1)/dt = -J^-1 J' J^-1`` (the general formula reduces to it) and no null space.
    """
    m, n = J.shape
    eig, vec = np.linalg.eigh(mm(J, J.T))
    smin = math.sqrt(max(eig[0], 0.0))
    smax = math.sqrt(max(eig[-1], 0.0))
    mu2 = damping_squared(smin, threshold, max_damping)
    A = mm(vec / (eig + mu2), vec.T)
    Jp = mm(J.T, A)  # Eq. (9)
    if m == n and mu2 == 0.0:
        Jp_dot = -mm(mm(Jp, Jdot), Jp)
        Jm = np.zeros((n, n))
        Jm_dot = np.zeros((n, n))
    else:
        JdJt = mm(Jdot, J.T)
        Jp_dot = mm(Jdot.T, A) - mm(mm(Jp, JdJt + JdJt.T), A)
        Jm = np.eye(n) - mm(Jp, J)  # Eq. (11)
        Jm_dot = -(mm(Jp_dot, J) + mm(Jp, Jdot))
    condition = smax / smin if smin > 0.0 else math.inf
    return Jp, Jm, Jp_dot, Jm_dot, condition, math.sqrt(mu2)


_DEFAULT_DAMPING = Damping()


def force_projectors(K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``K+ = K^T (K K^T)^-1`` (Eq. 10) and ``K- = I - K+ K`` (Eq. 12) for a full-rank K."""
    K_plus = K.T @ np.linalg.inv(K @ K.T)
    return K_plus, np.eye(K.shape[1]) - K_plus @ K


def force_projector_rates(
    K: np.ndarray, K_dot: np.ndarray, K_plus: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``d(K+)/dt`` and ``d(K-)/dt`` of [`force_projectors`][] for a ``K`` that moves.

    With ``S = K K^T``: ``(K+)' = K'^T S^-1 - K+ S' S^-1``, ``S' = K' K^T + K K'^T``,
    and ``(K-)' = -((K+)' K + K+ K')``.
    """
    S_inv = np.linalg.inv(K @ K.T)
    S_dot = K_dot @ K.T + K @ K_dot.T
    Kp_dot = K_dot.T @ S_inv - K_plus @ S_dot @ S_inv
    return Kp_dot, -(Kp_dot @ K + K_plus @ K_dot)


@kernel
def reference_rates(
    Jp: np.ndarray,
    Jm: np.ndarray,
    Jp_dot: np.ndarray,
    Jm_dot: np.ndarray,
    K_plus: np.ndarray,
    K_minus: np.ndarray,
    K_plus_rate: np.ndarray,
    K_minus_rate: np.ndarray,
    vf: np.ndarray,
    vf_dot: np.ndarray,
    vx: np.ndarray,
    vx_dot: np.ndarray,
    qd_dot: np.ndarray,
    qd_ddot: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The reference joint velocity ``qr'`` (Eq. 24, 49) and its exact derivative ``qr''``.

    ``qr' = J+ u + J- qd'`` with ``u = K+ v_f + K- v_x``, and
    ``qr'' = d(J+)/dt u + J+ u' + d(J-)/dt qd' + J- qd''``; ``v_f = Fd' - lambda (F - Fd)``,
    ``v_x = xd' - lambda (x - xd)`` (Eq. 25) and their derivatives. ``u' = K+ v_f' + K- v_x'``
    for a constant ``K`` (a plane); where the normal moves, ``u'`` adds
    ``d(K+)/dt v_f + d(K-)/dt v_x`` (``K_plus_rate``, ``K_minus_rate``; empty: none).
    An empty ``qd_dot`` (and ``qd_ddot``): no null-space term.
    """
    u = mv(K_plus, vf) + mv(K_minus, vx)
    du = mv(K_plus, vf_dot) + mv(K_minus, vx_dot)
    if K_plus_rate.size > 0:
        du = du + mv(K_plus_rate, vf) + mv(K_minus_rate, vx)
    qr_dot = mv(Jp, u)
    qr_ddot = mv(Jp_dot, u) + mv(Jp, du)
    if qd_dot.size > 0:
        qr_dot = qr_dot + mv(Jm, qd_dot)
        qr_ddot = qr_ddot + mv(Jm_dot, qd_dot) + mv(Jm, qd_ddot)
    return qr_dot, qr_ddot
