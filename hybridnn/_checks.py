"""Input checks shared by the public API (never ``assert``: it vanishes under -O)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from hybridnn.exceptions import ConfigurationError, ShapeError


def vector(value: npt.ArrayLike, size: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite float vector of length ``size``.

    Raises:
        ShapeError: if the shape is not ``(size,)`` or an entry is not finite.
    """
    # Contiguous and writeable, as the compiled kernels were built for: another kind of
    # array would compile another version of them in the middle of a control loop.
    arr = np.ascontiguousarray(value, dtype=float)
    if not arr.flags.writeable:
        arr = arr.copy()
    if arr.ndim == 0 and size == 1:
        arr = arr.reshape(1)
    if arr.shape != (size,):
        raise ShapeError(f"expected {name} of shape ({size},), got {arr.shape}", param=name)
    # A finite sum is the cheap common case (Python's sum of a short list costs less than
    # a NumPy reduction); only otherwise is each entry looked at.
    if not math.isfinite(sum(arr.tolist())) and not np.isfinite(arr).all():
        raise ShapeError(f"{name} has non-finite entries: {arr}", param=name)
    return arr


def positive(value: float, name: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float, checking that it is finite and positive.

    Raises:
        ConfigurationError: if it is negative, zero (unless allowed) or not finite.
    """
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{name} must be a number, got {value!r}", param=name) from exc
    if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ConfigurationError(f"{name} must be finite and {bound}, got {value!r}", param=name)
    return x


def per_axis(value: npt.ArrayLike, name: str, size: int = 6) -> np.ndarray:
    """A number (the same on every axis) or ``size`` numbers, finite, as ``(size,)``.

    Raises:
        ConfigurationError: for another shape or a non-finite entry.
    """
    given = np.asarray(value, dtype=float)
    if given.shape not in ((), (size,)) or not np.all(np.isfinite(given)):
        raise ConfigurationError(
            f"{name} must be a finite number or {size} finite numbers, got {value!r}", param=name
        )
    return np.broadcast_to(given, (size,)).copy()


def gain_matrix(value: npt.ArrayLike, size: int, name: str) -> np.ndarray:
    """A symmetric positive definite ``size x size`` gain from a scalar, a diagonal or a matrix.

    Raises:
        ConfigurationError: if it is not positive definite.
        ShapeError: if its shape fits none of the three forms.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        mat = positive(float(arr), name) * np.eye(size)
    elif arr.shape == (size,):
        mat = np.diag(arr)
    elif arr.shape == (size, size):
        mat = arr.copy()
    else:
        raise ShapeError(
            f"expected {name} as a scalar, shape ({size},) or ({size}, {size}), got {arr.shape}",
            param=name,
        )
    if not np.all(np.isfinite(mat)) or not np.allclose(mat, mat.T):
        raise ConfigurationError(f"{name} must be finite and symmetric, got {value!r}", param=name)
    if np.linalg.eigvalsh(mat).min() <= 0:
        raise ConfigurationError(f"{name} must be positive definite, got {value!r}", param=name)
    return mat
