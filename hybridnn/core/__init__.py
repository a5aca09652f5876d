"""The compiled core: the step in C++ on Pinocchio's own API, called without the GIL.

``plant_step.cpp`` (the four RK4 stages of
[`PinocchioPlant.step`][hybridnn.simulation.plant.PinocchioPlant.step]: frame Jacobian and
pose, the planes' springs and drag, joint friction, ABA) and ``controller_step.cpp`` (the
hybrid controller's evaluation, [`hybridnn.core.controller`][], its arithmetic in
``hybrid_math.hpp``; the continuous-time RK4 step of plant and controller; the sampled
closed loop of [`hybridnn.simulation.compiled_loop`][]), bound through ``ctypes``, which
releases the GIL around a foreign call. It is built when the package is installed
(scikit-build-core runs ``CMakeLists.txt`` against the ``pin`` wheel's own CMake config and
``cmeel-eigen``) and records the Pinocchio it was compiled against: a different Pinocchio at
run time refuses it, in one line. Without it, or with ``HYBRIDNN_CORE=0``, the NumPy
reference path runs, the same arithmetic; the first plant or controller that could have
used it says so once (never on import).
"""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from hybridnn.exceptions import ConfigurationError

#: The core's file in the package (an editable install keeps it in its build tree).
LIBRARY = "hybridnn_core.so"
#: What is printed once when a plant or controller runs the reference path for want of it.
MISSING = (
    "the compiled core is not built: the step runs in Python (`pip install .` builds it at "
    "install; it needs a C++ compiler)"
)


def library_path() -> Path | None:
    """The installed core: the first of the package's folders that holds it, or None."""
    for folder in __path__:
        path = Path(folder) / LIBRARY
        if path.is_file():
            return path
    return None


def pinocchio_version() -> str:
    """The Pinocchio this process runs (the core must have been compiled against it)."""
    return str(pin.__version__)


_lib: Any = None
_tried = False
_told = False


def load() -> Any:
    """The built core (a ``ctypes`` library), or None (not built, refused, ``HYBRIDNN_CORE=0``).

    A core compiled against another Pinocchio than the one running is refused (its ABI
    differs): one line says so, once, and the reference path runs.
    """
    global _lib, _tried
    if os.environ.get("HYBRIDNN_CORE", "1") == "0":
        return None
    if _lib is None and not _tried:
        _tried = True
        path = library_path()
        if path is None:
            return None
        lib = ctypes.CDLL(str(path))
        lib.hybridnn_pinocchio_version.restype = ctypes.c_char_p
        built = lib.hybridnn_pinocchio_version().decode()
        if built != pinocchio_version():
            _say(
                f"the compiled core was built against Pinocchio {built}, this is "
                f"{pinocchio_version()}: the step runs in Python (reinstall hybridnn to rebuild it)"
            )
            return None
        _bind(lib)
        _lib = lib
    return _lib


def _bind(lib: Any) -> None:
    """The C functions' argument and result types."""
    d, p, i, vp = (
        ctypes.c_double,
        ctypes.POINTER(ctypes.c_double),
        ctypes.c_int,
        ctypes.c_void_p,
    )
    lib.hybridnn_plant_new.restype = vp
    lib.hybridnn_plant_new.argtypes = [
        ctypes.c_char_p,
        ctypes.c_long,
        i,
        i,
        p,
        p,
        p,
        p,
        d,
        d,
        p,
        p,
        d,
    ]
    lib.hybridnn_plant_free.argtypes = [vp]
    lib.hybridnn_plant_step.argtypes = [vp, p, p, p, d, p, p, p]
    lib.hybridnn_plant_run.argtypes = [vp, p, p, p, d, p, ctypes.c_long, p, p, p]
    long, cp = ctypes.c_long, ctypes.c_char_p
    lib.hybridnn_controller_new.restype = vp
    lib.hybridnn_controller_new.argtypes = [cp, long, cp, long, i, i, i, i]
    lib.hybridnn_controller_free.argtypes = [vp]
    lib.hybridnn_controller_set.argtypes = [vp, cp, vp, long, long]
    lib.hybridnn_controller_network.argtypes = [vp, vp, long, long]
    for name in ("controller_input_size", "controller_output_size", "loop_log_size"):
        getattr(lib, f"hybridnn_{name}").restype = long
        getattr(lib, f"hybridnn_{name}").argtypes = [vp]
    lib.hybridnn_controller_evaluate.argtypes = [vp, vp, vp]
    lib.hybridnn_plant_contact.argtypes = [vp, p, p, d, p]
    lib.hybridnn_controller_time.argtypes = [vp, vp, vp, long, i, vp]
    lib.hybridnn_continuous_step.argtypes = [vp, vp, vp, vp, vp, vp, vp, vp, d]
    lib.hybridnn_loop_run.restype = long
    lib.hybridnn_loop_run.argtypes = [vp, vp, vp, vp, long, long, vp, vp, vp, vp]


def _say(line: str) -> None:
    """One line about the core on stderr, once per process."""
    global _told
    if not _told:
        _told = True
        print(f"hybridnn: {line}", file=sys.stderr)


def say_missing() -> None:
    """Say once per process that the core is missing (not with ``HYBRIDNN_CORE=0``)."""
    if os.environ.get("HYBRIDNN_CORE", "1") != "0":
        _say(MISSING)


def _ptr(a: np.ndarray | None) -> Any:
    return None if a is None else a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class CorePlant:
    """The compiled RK4 step of one plant (its model, tool frame, planes, friction).

    Args:
        lib: The loaded core ([`load`][hybridnn.core.load]).
        model: The arm's Pinocchio model.
        frame: The tool frame's id.
        planes: ``(points (p, 3), normals (p, 3), stiffness (p,), mu (p,))``.
        half: Half side of a finite square surface (negative: none).
        slip: The drag's slip speed [m/s].
        damping: Joint damping ``(nv,)`` or empty; ``coulomb`` likewise, ``joint_slip``.

    Raises:
        ConfigurationError: if the core cannot load the model.
    """

    def __init__(
        self,
        lib: Any,
        model: pin.Model,
        frame: int,
        planes: tuple[np.ndarray, ...],
        half: float,
        slip: float,
        damping: np.ndarray,
        coulomb: np.ndarray,
        joint_slip: float,
    ) -> None:
        """Hand the model and the contact's settings to the core."""
        self._lib = lib
        data = model.saveToString().encode()
        self._keep = [np.ascontiguousarray(a, dtype=float) for a in planes]
        self._friction = [
            np.ascontiguousarray(a, dtype=float) if a.size else None for a in (damping, coulomb)
        ]
        points, normals, stiffness, mu = self._keep
        self._handle = lib.hybridnn_plant_new(
            data,
            len(data),
            int(frame),
            int(normals.shape[0]),
            _ptr(points),
            _ptr(normals),
            _ptr(stiffness),
            _ptr(mu),
            float(half),
            float(slip),
            _ptr(self._friction[0]),
            _ptr(self._friction[1]),
            float(joint_slip),
        )
        if not self._handle:
            raise ConfigurationError("the compiled core could not load the arm's model")
        self.nv = model.nv
        n = model.nv
        self._buffers = [
            np.zeros(n),
            np.zeros(n),
            np.zeros(n),
            np.zeros(3),
            np.zeros(n),
            np.zeros(n),
        ]
        pointers = [_ptr(b) for b in self._buffers]
        self._before, self._after = pointers[:3], pointers[3:]  # q v tau | offsets q v

    def step(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, offsets: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` after one RK4 step of ``dt`` (offsets at ``t``, ``t + dt/2``, ``t + dt``)."""
        buffers = self._buffers  # q, v, tau, offsets in; q, v out (their pointers made once)
        buffers[0][:], buffers[1][:], buffers[2][:], buffers[3][:] = q, v, tau, offsets
        self._lib.hybridnn_plant_step(self._handle, *self._before, float(dt), *self._after)
        return buffers[4].copy(), buffers[5].copy()

    @property
    def handle(self) -> Any:
        """The core's plant, for the core's closed loop.

        ([`CoreController.run`][hybridnn.core.controller.CoreController.run]).
        """
        return self._handle

    def run(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, steps: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``steps`` steps in a C++ loop (no Python, no GIL): final ``(q, v)``, each step's [us].

        The surface is not displaced (offsets zero); the torque is held.
        """
        times, q_out, v_out = np.empty(int(steps)), np.empty(self.nv), np.empty(self.nv)
        qa, va, ta = (np.ascontiguousarray(x, dtype=float) for x in (q, v, tau))
        zero = np.zeros(3)
        self._lib.hybridnn_plant_run(
            self._handle,
            _ptr(qa),
            _ptr(va),
            _ptr(ta),
            float(dt),
            _ptr(zero),
            int(steps),
            _ptr(times),
            _ptr(q_out),
            _ptr(v_out),
        )
        return q_out, v_out, times

    def __del__(self) -> None:
        """Free the core's plant."""
        if getattr(self, "_handle", None):
            self._lib.hybridnn_plant_free(self._handle)
            self._handle = None
