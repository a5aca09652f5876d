"""The compiled core: the step in C++ on Pinocchio's own API, called without the GIL.

``plant_step.cpp`` (the four RK4 stages of
[`PinocchioPlant.step`][hybridnn.simulation.plant.PinocchioPlant.step]: frame Jacobian and
pose, the planes' springs and drag, joint friction, ABA) and ``controller_step.cpp`` (the
hybrid controller's evaluation, [`hybridnn.core.controller`][], its arithmetic in
``hybrid_math.hpp``; the continuous-time RK4 step of plant and controller; the sampled
closed loop of [`hybridnn.simulation.compiled_loop`][]), bound with nanobind as the module
``hybridnn.core.native`` (``bindings.cpp``): its settings, inputs, outputs and state are
classes with named fields (``settings.hpp``), and each call releases the GIL while it
computes. It is built when the package is installed (scikit-build-core runs
``CMakeLists.txt`` against the ``pin`` wheel's own CMake config and ``cmeel-eigen``) and
records the Pinocchio it was compiled against: a different Pinocchio at run time refuses
it, in one line. Without it, or with ``HYBRIDNN_CORE=0``, the NumPy reference path runs,
the same arithmetic; the first plant or controller that could have used it says so once
(never on import).
"""

from __future__ import annotations

import os
import sys
from types import ModuleType

import numpy as np
import pinocchio as pin

from hybridnn.exceptions import ConfigurationError

#: What is printed once when a plant or controller runs the reference path for want of it.
MISSING = (
    "the compiled core is not built: the step runs in Python (`pip install .` builds it at "
    "install; it needs a C++ compiler)"
)


def pinocchio_version() -> str:
    """The Pinocchio this process runs (the core must have been compiled against it)."""
    return str(pin.__version__)


def _extension() -> ModuleType | None:
    """The extension module, or None where it is not installed.

    An editable install rebuilds it on this import when a source changed; a rebuild that
    fails (an editable install made with build isolation has lost its build requirements)
    leaves the last build, imported on the second try, and says so.

    Raises:
        ImportError: for an extension that is installed but does not load.
    """
    from importlib.util import find_spec

    try:
        if find_spec("hybridnn.core.native") is None:
            return None
    except Exception as exc:  # noqa: BLE001 - the editable rebuild's failure, whatever it is
        _say(f"the compiled core could not be rebuilt ({type(exc).__name__}): its last build runs")
    from hybridnn.core import native  # type: ignore[attr-defined]

    return native  # type: ignore[no-any-return]


_lib: ModuleType | None = None
_tried = False
_told = False


def load() -> ModuleType | None:
    """The built core (the ``native`` module), or None (not built, refused, ``HYBRIDNN_CORE=0``).

    A core compiled against another Pinocchio than the one running is refused (its ABI
    differs): one line says so, once, and the reference path runs.
    """
    global _lib, _tried
    if os.environ.get("HYBRIDNN_CORE", "1") == "0":
        return None
    if _lib is None and not _tried:
        _tried = True
        try:
            lib = _extension()
        except ImportError as exc:
            _say(f"the compiled core does not load ({exc}): the step runs in Python")
            return None
        if lib is None:
            return None
        built = str(lib.PINOCCHIO_VERSION)
        if built != pinocchio_version():
            _say(
                f"the compiled core was built against Pinocchio {built}, this is "
                f"{pinocchio_version()}: the step runs in Python (reinstall hybridnn to rebuild it)"
            )
            return None
        _lib = lib
    return _lib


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


def _vector(a: np.ndarray) -> np.ndarray:
    """A float vector (an empty one for none)."""
    return np.ascontiguousarray(a, dtype=float).reshape(-1)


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
        ConfigurationError: if the core cannot load the model or refuses a setting.
    """

    def __init__(
        self,
        lib: ModuleType,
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
        points, normals, stiffness, mu = (np.asarray(a, dtype=float) for a in planes)
        settings = lib.PlantSettings()
        settings.points, settings.normals = points.reshape(-1, 3), normals.reshape(-1, 3)
        settings.stiffness, settings.mu = _vector(stiffness), _vector(mu)
        settings.half, settings.slip, settings.joint_slip = half, slip, joint_slip
        settings.joint_damping, settings.joint_coulomb = _vector(damping), _vector(coulomb)
        try:
            self.native = lib.PlantCore(model.saveToString(), int(frame), settings)
        except (ValueError, RuntimeError) as exc:
            raise ConfigurationError(f"the compiled core could not load the plant: {exc}") from exc
        self.nv = model.nv

    def step(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, offsets: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` after one RK4 step of ``dt`` (offsets at ``t``, ``t + dt/2``, ``t + dt``)."""
        return self.native.step(q, v, tau, dt, offsets)  # type: ignore[no-any-return]

    def run(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, steps: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``steps`` steps in a C++ loop (no Python, no GIL): final ``(q, v)``, each step's [us].

        The surface is not displaced (offsets zero); the torque is held.
        """
        return self.native.run(q, v, tau, dt, int(steps))  # type: ignore[no-any-return]
