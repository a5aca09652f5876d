"""The compiled core: the step in C++ on Pinocchio's own API, called without the GIL.

``plant_step.cpp`` (the four RK4 stages of
[`PinocchioPlant.step`][hybridnn.simulation.plant.PinocchioPlant.step]: frame Jacobian and
pose, the planes' springs and drag, joint friction, ABA) and ``controller_step.cpp`` (the
hybrid controller's evaluation, [`hybridnn.core.controller`][], its arithmetic in
``hybrid_math.hpp``; the continuous-time RK4 step of plant and controller; the sampled
closed loop of [`hybridnn.simulation.compiled_loop`][]), bound through ``ctypes``, which
releases the GIL around a foreign call. It is built on demand, not at install:
``hybridnn compile --core`` runs g++ on it against the headers and libraries the ``pin``
wheel ships (its ``cmeel.prefix``) and Eigen's from ``cmeel-eigen`` (the ``core`` extra):
its two sources side by side, about a minute, 3.3 GB for the larger, into the user's cache
(``HYBRIDNN_CORE_DIR``, else ``~/.cache/hybridnn``). Without it, or with
``HYBRIDNN_CORE=0``, the Python path runs, the same arithmetic; the first plant that could
have used it says so once.
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import shutil
import subprocess
import sys
import time
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from hybridnn.exceptions import ConfigurationError

_log = logging.getLogger(__name__)

#: The core's sources: the plant's step, the controller's evaluation and its arithmetic.
SOURCES = tuple(Path(__file__).with_name(n) for n in ("plant_step.cpp", "controller_step.cpp"))
HEADERS = tuple(
    Path(__file__).with_name(n)
    for n in ("hybrid_math.hpp", "hybrid_controller.hpp", "closed_loops.hpp")
)
#: Pinocchio's interface definitions, as its own CMake config gives them to a user.
DEFINES = (
    "BOOST_MPL_LIMIT_LIST_SIZE=30",
    "BOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "BOOST_FUSION_INVOKE_MAX_ARITY=12",
    "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
    "NDEBUG",
)
#: What is printed once when a plant runs the Python path for want of the core.
MISSING = (
    "the compiled core is not built: the step runs in Python (`hybridnn compile --core` "
    "builds it, about a minute; it needs g++ and the `core` extra)"
)


def prefix() -> Path:
    """The ``pin`` wheel's prefix (``cmeel.prefix``: include/, lib/)."""
    return Path(pin.__file__).resolve().parents[4]


def library_path() -> Path:
    """Where the core of this source, this library and this Pinocchio is built."""
    root = os.environ.get("HYBRIDNN_CORE_DIR") or Path.home() / ".cache" / "hybridnn"
    digest = hashlib.sha256(b"".join(f.read_bytes() for f in SOURCES + HEADERS)).hexdigest()[:12]
    tag = f"core-{version('hybridnn')}-pin{pin.__version__}-{digest}"
    return Path(root) / f"{tag}.so"


def _compile(cxx: str, root: Path, tmp: Path) -> None:
    """Each source compiled at once (a core each), then linked into ``tmp``.

    Raises:
        ConfigurationError: when g++ fails (its output in the message).
    """
    eigen = root / "include" / "eigen3"
    flags = [
        cxx,
        "-std=c++17",
        "-O2",
        "-fPIC",
        *(f"-D{d}" for d in DEFINES),
        f"-I{root / 'include'}",
        f"-I{eigen}",
    ]
    objects = [tmp.with_suffix(f".{src.stem}.o") for src in SOURCES]
    link = [
        cxx,
        "-shared",
        *map(str, objects),
        f"-L{root / 'lib'}",
        "-lpinocchio_default",
        "-lboost_serialization",
        f"-Wl,-rpath,{root / 'lib'}",
        "-o",
        str(tmp),
    ]
    try:
        jobs = [
            subprocess.Popen(
                [*flags, "-c", str(src), "-o", str(obj)], stderr=subprocess.PIPE, text=True
            )
            for src, obj in zip(SOURCES, objects, strict=True)
        ]
        logs = [job.communicate()[1] for job in jobs]  # read to the end: no full pipe
        errors = [log for job, log in zip(jobs, logs, strict=True) if job.returncode]
        proc = subprocess.run(link, capture_output=True, text=True) if not errors else None
        if errors or proc is None or proc.returncode != 0:
            tmp.unlink(missing_ok=True)
            log = "".join(errors) or ("" if proc is None else proc.stderr)
            raise ConfigurationError(f"building the core failed:\n{log[-4000:]}")
    finally:
        for obj in objects:
            obj.unlink(missing_ok=True)


def build(compiler: str | None = None, *, force: bool = False) -> tuple[Path, float]:
    """Compile the core; return its path and the compile time [s] (0: already built).

    Raises:
        ConfigurationError: without a C++ compiler or Eigen's headers, or when g++ fails
            (its output in the message).
    """
    if library_path().is_file() and not force:
        return library_path(), 0.0
    cxx = compiler or os.environ.get("CXX") or shutil.which("g++") or shutil.which("c++")
    if cxx is None:
        raise ConfigurationError("no C++ compiler found (g++): the core cannot be built")
    root = prefix()
    eigen = root / "include" / "eigen3"
    if not (eigen / "Eigen").is_dir():
        raise ConfigurationError(
            f"Eigen's headers are not under {root / 'include'}: pip install 'hybridnn[core]' "
            "(cmeel-eigen)"
        )
    out = library_path()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(f".{os.getpid()}.tmp")
    t0 = time.perf_counter()
    _compile(cxx, root, tmp)
    tmp.replace(out)  # whole or not at all: another process may be loading it
    stem = out.name.rsplit("-", 1)[0]  # this version's cores of an older source: stale
    for old in out.parent.glob(f"{stem}-*.so"):
        if old != out:
            old.unlink(missing_ok=True)
    return out, time.perf_counter() - t0


_lib: Any = None
_told = False


def load() -> Any:
    """The built core (a ``ctypes`` library), or None (not built, or ``HYBRIDNN_CORE=0``)."""
    global _lib
    if os.environ.get("HYBRIDNN_CORE", "1") == "0":
        return None
    if _lib is None:
        path = library_path()
        if not path.is_file():
            return None
        lib = ctypes.CDLL(str(path))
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
        _lib = lib
    return _lib


def say_missing() -> None:
    """Say once per process that the core is missing (on the log's info level and stderr)."""
    global _told
    if not _told and os.environ.get("HYBRIDNN_CORE", "1") != "0":
        _told = True
        print(f"hybridnn: {MISSING}", file=sys.stderr)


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
