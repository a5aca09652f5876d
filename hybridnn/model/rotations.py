"""Task-space errors: translation difference and the SO(3) log error for orientation rows.

The pose task's orientation error is ``e_R = log3(R Rd^T)`` (a world-frame rotation
vector, no Euler angles). With ``Rd`` constant and ``E = R Rd^T``,
``E' = [omega] E``, so ``e_R' = Jlog3(E) E^T omega``; on the closed loop
``omega = -lambda e_R`` this gives ``e_R' = -lambda e_R`` exactly, since ``e_R`` is
the axis of ``E``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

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
    E = R @ Rd.T
    e = pin.log3(E)
    return e, pin.Jlog3(E) @ E.T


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
