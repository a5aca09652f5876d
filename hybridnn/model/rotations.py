"""Task-space errors: translation difference and the SO(3) log error for orientation rows.

The pose task's orientation error is ``e_R = log3(R Rd^T)`` (a world-frame rotation
vector, no Euler angles). With ``Rd`` constant and ``E = R Rd^T``,
``E' = [omega] E``, so ``e_R' = Jlog3(E) E^T omega``; on the closed loop
``omega = -lambda e_R`` this gives ``e_R' = -lambda e_R`` exactly, since ``e_R`` is
the axis of ``E``.
"""

from __future__ import annotations

import math

import numpy as np

from hybridnn._jit import kernel, mm
from hybridnn.exceptions import ConfigurationError, ShapeError


def rotation_matrix(value: object, what: str) -> np.ndarray:
    """``value`` as a ``(3, 3)`` rotation matrix.

    Raises:
        ConfigurationError: if it is None.
        ShapeError: if it is not a rotation matrix.
    """
    if value is None:
        raise ConfigurationError(f"{what} is needed (a 3x3 rotation matrix)")
    R = np.asarray(value, dtype=float)
    if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-6):
        raise ShapeError(f"{what} must be a (3, 3) rotation matrix, got {R!r}")
    return R


def orientation_error(R: np.ndarray, Rd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The log error ``e_R = log3(R Rd^T)`` and the matrix ``Jlog3(E) E^T``.

    Args:
        R: Current orientation ``(3, 3)``.
        Rd: Desired orientation ``(3, 3)``.

    Returns:
        ``(e_R, D)`` with ``e_R' = D (omega - omega_d)``, ``omega`` the world-frame
        angular velocity (exact for constant ``Rd``).
    """
    return log_error(np.ascontiguousarray(R, dtype=float), np.ascontiguousarray(Rd, dtype=float))


@kernel
def log3(R: np.ndarray) -> np.ndarray:
    """``log3(R)``: the rotation vector ``theta a`` of a rotation matrix (Pinocchio's ``log3``).

    ``theta = atan2(|w| / 2, (tr R - 1) / 2)`` with ``w = (R - R^T)^v = 2 sin(theta) a``
    is accurate at every angle; near ``pi``, where ``w`` vanishes, the axis comes from
    the symmetric part ``(R + R^T) / 2 = cos(theta) I + (1 - cos(theta)) a a^T``.
    (Written here so that the controller's compiled step can call it.)
    """
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    s2 = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])  # 2 sin(theta)
    theta = math.atan2(0.5 * s2, c)
    if theta < 1e-5:
        return (0.5 + theta * theta / 12.0) * w  # theta / (2 sin theta), to O(theta^4)
    if theta < math.pi - 1e-3:
        return (theta / s2) * w
    k = 0  # the axis' largest component, from the diagonal
    for i in range(1, 3):
        if R[i, i] > R[k, k]:
            k = i
    axis = np.empty(3)
    axis[k] = math.sqrt(max((R[k, k] - c) / (1.0 - c), 0.0))
    if w[k] < 0.0:
        axis[k] = -axis[k]
    for j in range(3):
        if j != k:
            axis[j] = 0.5 * (R[k, j] + R[j, k]) / ((1.0 - c) * axis[k])
    return (theta / math.sqrt(axis @ axis)) * axis


@kernel
def jlog3(R: np.ndarray) -> np.ndarray:
    """Pinocchio's ``Jlog3(R)``: ``I + [w]/2 + (1/theta^2 - cot(theta/2)/(2 theta)) [w]^2``.

    ``w = log3(R)``, ``theta = |w|``; the coefficient tends to ``1/12`` at ``theta = 0``.
    """
    return jlog3_of(log3(R))


@kernel
def jlog3_of(w: np.ndarray) -> np.ndarray:
    """[`jlog3`][] from the rotation vector ``w = log3(R)`` itself."""
    theta = math.sqrt(w @ w)
    if theta < 1e-4:
        alpha = 1.0 / 12.0 + theta * theta / 720.0
    else:
        half = 0.5 * theta
        alpha = 1.0 / (theta * theta) - math.cos(half) / (2.0 * theta * math.sin(half))
    S = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    return np.eye(3) + 0.5 * S + alpha * mm(S, S)


@kernel
def log_error(R: np.ndarray, Rd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The arithmetic of [`orientation_error`][]: ``E = R Rd^T``, ``(log3 E, Jlog3(E) E^T)``."""
    E = mm(R, Rd.T)
    e = log3(E)
    return e, mm(jlog3_of(e), E.T)


def tool_axis_rotation(axis: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
    """A rotation whose z axis is ``axis``, its x axis as close as possible to ``reference``."""
    z = np.asarray(axis, dtype=float)
    z = z / np.linalg.norm(z)
    ref = np.array([1.0, 0.0, 0.0]) if reference is None else np.asarray(reference, dtype=float)
    if abs(ref @ z) > 0.95:
        ref = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])
