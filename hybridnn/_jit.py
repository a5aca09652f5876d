"""The optional compiler: numba's ``njit`` where numba is installed, plain Python otherwise.

The per-step arithmetic of the controller and the plant
([`hybridnn.control.kernels`][hybridnn.control.kernels],
[`hybridnn.control.network_kernels`][hybridnn.control.network_kernels],
[`hybridnn.simulation.kernels`][hybridnn.simulation.kernels], and the kernels beside their concepts)
is written once, in NumPy that numba compiles. With numba (a dependency of the package on CPython, a
wheel) each kernel is compiled on its first call (about 20 s for all of them, once) and cached on
disk (``__pycache__`` beside the module, or ``NUMBA_CACHE_DIR``), so later processes load them in
about 0.3 s ([`Controller.warm_up`][hybridnn.control.interface.Controller.warm_up] does it before a
real-time loop). ``HYBRIDNN_JIT=0`` in the environment, or a machine without numba, runs the same
functions as Python (the pure path: slower, the same numbers to rounding); every kernel keeps its
Python function as ``.py_func``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

F = TypeVar("F", bound=Callable[..., Any])

#: Whether the kernels are compiled in this process.
COMPILED = False
_njit: Callable[..., Any] | None = None
if os.environ.get("HYBRIDNN_JIT", "1").strip().lower() not in ("0", "false", "no", "off"):
    try:
        from numba import njit as _numba_njit
    except ImportError:  # pragma: no cover - numba is a dependency; a bare install may lack it
        pass
    else:
        _njit = _numba_njit
        COMPILED = True


def kernel(fn: F) -> F:
    """Compile ``fn`` with numba (cached, no Python objects inside); the function as-is without.

    The compiled function keeps the Python one as ``.py_func`` (numba's attribute), and so
    does the uncompiled one, so tests compare the two paths on the same inputs.
    """
    if _njit is None:
        fn.py_func = fn  # type: ignore[attr-defined]
        return fn
    return _njit(cache=True, nogil=True)(fn)  # type: ignore[no-any-return]


def _matmul(A: Any, B: Any) -> Any:
    """``A @ B`` of two matrices by loops: for the kernels' 7 x 7, cheaper than a BLAS call."""
    n, k = A.shape
    m = B.shape[1]
    C = np.zeros((n, m))
    for i in range(n):
        for p in range(k):
            a = A[i, p]
            for j in range(m):
                C[i, j] += a * B[p, j]
    return C


def _matvec(A: Any, x: Any) -> Any:
    """``A @ x`` of a matrix and a vector by loops."""
    n, k = A.shape
    y = np.zeros(n)
    for i in range(n):
        s = 0.0
        for p in range(k):
            s += A[i, p] * x[p]
        y[i] = s
    return y


#: ``A @ B`` (matrices) and ``A @ x`` (a vector) inside kernels: loops when compiled,
#: NumPy's product otherwise.
mm: Callable[[Any, Any], Any] = np.dot
mv: Callable[[Any, Any], Any] = np.dot
if _njit is not None:
    mm = _njit(cache=True, nogil=True)(_matmul)
    mv = _njit(cache=True, nogil=True)(_matvec)
