"""The names a scenario may give its controller, its plant and its surface, and their builders.

A new controller, plant or surface is one module and one registration; the name is then
valid in a scenario file (``[controller] type``, ``[simulation] plant``, ``[surface]
type``), in ``hybridnn run --set`` and in ``hybridnn compare --controllers``::

    from hybridnn import ControllerContext, register_controller

    @register_controller("my-pd")
    def build(ctx: ControllerContext) -> Controller:
        return MyPD(ctx.robot, ctx.surface, ctx.force, ctx.motion, period=ctx.period)

The library's own entries are registered here by module path and imported when first
built, so this module imports none of them. A name of one's own may not shadow them, nor a
row of ``hybridnn compare`` ([`COMPARE_ROWS`][]).

Plugins bring registrations from outside (a plugin is a module whose import registers, or
a function that does when called): ``hybridnn run|compare|sweep --plugin MODULE`` imports
one before the scenario is read ([`load_plugin`][]); the modules named in the environment
variable [`PLUGINS_ENV`][] and the installed packages' entry points of the group
[`PLUGIN_GROUP`][] are loaded once per process, at the first look-up of a name
([`load_plugins`][]), so a sweep's worker processes have them too.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import os
import sys
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic, TypeVar

import numpy as np

from hybridnn.exceptions import ConfigurationError, PluginError

if TYPE_CHECKING:
    from hybridnn.control.hybrid import HybridController
    from hybridnn.control.interface import Controller
    from hybridnn.control.references import ForceProfiles, Profile, Sinusoid
    from hybridnn.model.friction import Friction
    from hybridnn.model.robot import RobotModel
    from hybridnn.model.surface import Surface
    from hybridnn.scenarios.scenario import Scenario
    from hybridnn.scenarios.surface_keys import SurfaceSection
    from hybridnn.simulation.faults import Faults
    from hybridnn.simulation.plant import Plant


@dataclass(frozen=True)
class ControllerContext:
    """What a controller's builder is given: the scenario's task, as its controller sees it.

    Attributes:
        scenario: The scenario (its sections typed).
        robot: The controller's model of the arm (the true kinematics).
        surface: The controller's surface (``[controller] stiffness_scale`` applied).
        force: The desired force profile.
        motion: The desired path.
        q0: The start configuration.
        orientation: A pose task's desired tool rotation ``(3, 3)``, else None.
        nominal: The gravity model of a baseline: the scenario's nominal model (the arm
            itself for the ``known`` compensator, and for ``type = "hybridnn"``, whose
            controller holds its own in ``hybrid.nominal``).
        period: The control period [s].
        hybrid: The scenario's hybrid controller (Eq. 28), with the defaults derived for
            this arm: its gains and limits are there to be reused.
    """

    scenario: Scenario
    robot: RobotModel
    surface: Surface
    force: Sinusoid | ForceProfiles
    motion: Profile
    q0: np.ndarray
    orientation: np.ndarray | None
    nominal: RobotModel
    period: float
    hybrid: HybridController


@dataclass(frozen=True)
class PlantContext:
    """What a plant's builder is given.

    Attributes:
        scenario: The scenario (its sections typed).
        robot: The arm, as its URDF has it (no rotor inertia).
        surface: The surface, as the plant has it.
        faults: What the plant and the sensor do wrong (``[faults]``).
        friction: The surface's and the joints' friction.
        armature: The rotor inertias ``(nv,)`` [kg m^2], or None.
        q0: The start configuration.
        force_max: The largest desired force [N].
    """

    scenario: Scenario
    robot: RobotModel
    surface: Surface
    faults: Faults
    friction: Friction
    armature: np.ndarray | None
    q0: np.ndarray
    force_max: float


B = TypeVar("B", bound=Callable[..., Any])

#: The entry-point group of installed plugins: each entry names a module (imported) or a
#: function (called with no arguments) that registers controllers, plants or surfaces.
PLUGIN_GROUP = "hybridnn.plugins"
#: The environment variable naming plugins every process loads (modules or ``.py`` files,
#: separated by ``os.pathsep``): ``--plugin`` sets it for the command's worker processes.
PLUGINS_ENV = "HYBRIDNN_PLUGINS"
#: The paper's controller in continuous time: a row of ``hybridnn compare``, no controller.
CONTINUOUS = "hybridnn-continuous"
#: The rows of ``hybridnn compare`` that are not registered controllers, and what each is:
#: a controller's name may not shadow them.
COMPARE_ROWS = {CONTINUOUS: "the row of `hybridnn compare` that runs hybridnn in continuous time"}
#: What ``hybridnn compare`` runs unless told: the paper's controller in both modes and the
#: two textbook baselines.
DEFAULT_CONTROLLERS = ("hybridnn", CONTINUOUS, "raibert-craig", "impedance")


class Registry(Generic[B]):
    """Names and their builders; iterating gives the names, in registration order.

    The library's own names (``builtins``) and the ``reserved`` ones cannot be registered
    again, replaced or removed. A look-up (``in``, iterating, [`builder`][]) first loads
    the plugins ([`load_plugins`][]).
    """

    def __init__(
        self, kind: str, builtins: dict[str, str], reserved: dict[str, str] | None = None
    ) -> None:
        """A registry of ``kind`` (for messages) with the library's own entries.

        Args:
            kind: What it holds, e.g. ``"controller"``.
            builtins: Name -> ``"module:function"``, imported when first built.
            reserved: Names that are not entries but may not be registered -> what they are.
        """
        self.kind = kind
        self._entries: dict[str, B | str] = dict(builtins)
        self._builtins = dict(builtins)
        self._reserved = dict(reserved or {})

    def _check_free(self, name: object, replace: bool) -> str:
        """``name`` if a builder may be registered under it.

        Raises:
            ConfigurationError: naming what the name would shadow.
        """
        if not isinstance(name, str) or not name.strip() or name != name.strip():
            raise ConfigurationError(
                f"a {self.kind} name must be a non-empty word, got {name!r}", param="name"
            )
        if name in self._reserved:
            raise ConfigurationError(
                f"a {self.kind} named {name!r} would shadow {self._reserved[name]}; "
                "choose another name",
                param="name",
            )
        if name in self._builtins:
            raise ConfigurationError(
                f"a {self.kind} named {name!r} would shadow the library's own "
                f"{self.kind} {name!r} ({self._builtins[name]}); choose another name",
                param="name",
            )
        if name in self._entries and not replace:
            raise ConfigurationError(
                f"a {self.kind} named {name!r} is already registered (replace=True to replace it)",
                param="name",
            )
        return name

    def register(self, name: str, builder: B | None = None, *, replace: bool = False) -> Any:
        """Register ``builder`` under ``name`` (or, without a builder, a decorator that does).

        Args:
            name: The name scenario files give it.
            builder: What builds it (see the registry's builder type).
            replace: Replace an entry of one's own already registered under ``name``.

        Raises:
            ConfigurationError: for a name that is not a non-empty word, a name that
                shadows one of the library's own or a reserved one (even with
                ``replace``), a name already taken (unless ``replace``), or a builder that
                is not callable.
        """
        self._check_free(name, replace)
        if builder is None:

            def decorator(fn: B) -> B:
                self.register(name, fn, replace=replace)
                return fn

            return decorator
        if not callable(builder):
            raise ConfigurationError(
                f"the builder of {self.kind} {name!r} is not callable", param="builder"
            )
        self._entries[name] = builder
        return builder

    def unregister(self, name: str) -> None:
        """Remove ``name`` (a test's own entry, say).

        Raises:
            ConfigurationError: for a name not registered, or one of the library's own.
        """
        self.builder(name)
        if name in self._builtins:
            raise ConfigurationError(
                f"{self.kind} {name!r} is the library's own: it cannot be removed", param="name"
            )
        del self._entries[name]

    def builder(self, name: str) -> B:
        """The builder registered under ``name``.

        Raises:
            ConfigurationError: for a name not registered, listing those that are.
        """
        if name not in self:
            raise ConfigurationError(f"unknown {self.kind} {name!r}; registered: {', '.join(self)}")
        entry = self._entries[name]
        if isinstance(entry, str):
            module, _, attr = entry.partition(":")
            entry = getattr(importlib.import_module(module), attr)
            self._entries[name] = entry
        return entry  # type: ignore[return-value]

    @property
    def library(self) -> tuple[str, ...]:
        """The library's own names, in registration order (no plugin is loaded for them)."""
        return tuple(self._builtins)

    def __contains__(self, name: object) -> bool:
        load_plugins()
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        load_plugins()
        return iter(list(self._entries))

    def __len__(self) -> int:
        load_plugins()
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self._entries)})"


ControllerBuilder = Callable[[ControllerContext], "Controller"]
PlantBuilder = Callable[[PlantContext], "Plant"]
SurfaceBuilder = Callable[["SurfaceSection"], "Surface"]

#: The controllers a scenario may name (``[controller] type``).
CONTROLLERS: Registry[ControllerBuilder] = Registry(
    "controller",
    {
        "hybridnn": "hybridnn.scenarios.baselines:hybrid",
        "raibert-craig": "hybridnn.scenarios.baselines:raibert_craig",
        "impedance": "hybridnn.scenarios.baselines:impedance",
        "admittance": "hybridnn.scenarios.baselines:admittance",
        "fzi-force": "hybridnn.scenarios.baselines:fzi_force",
        "fzi-compliance": "hybridnn.scenarios.baselines:fzi_compliance",
        "franka-force": "hybridnn.scenarios.baselines:franka_force",
        "osc": "hybridnn.scenarios.baselines:osc",
    },
    reserved=COMPARE_ROWS,
)
#: The plants a scenario may name (``[simulation] plant``).
PLANTS: Registry[PlantBuilder] = Registry(
    "plant",
    {
        "pinocchio": "hybridnn.scenarios.plants:pinocchio_plant",
        "mujoco": "hybridnn.scenarios.plants:mujoco_plant",
    },
)
#: The surfaces a scenario may name (``[surface] type``).
SURFACES: Registry[SurfaceBuilder] = Registry(
    "surface",
    {
        "plane": "hybridnn.scenarios.surfaces:plane",
        "planes": "hybridnn.scenarios.surfaces:planes",
        "sphere": "hybridnn.scenarios.surfaces:sphere",
        "cylinder": "hybridnn.scenarios.surfaces:cylinder",
        "heightmap": "hybridnn.scenarios.surfaces:heightmap",
    },
)


def register_controller(name: str, builder: ControllerBuilder | None = None, **kw: Any) -> Any:
    """Make ``name`` a controller of scenario files and ``hybridnn compare``.

    ``builder(ctx: ControllerContext) -> Controller``; usable as a decorator.

    Raises:
        ConfigurationError: for a name taken, or one that shadows a library controller
            or a row of ``hybridnn compare`` (``hybridnn-continuous``), naming it.
    """
    return CONTROLLERS.register(name, builder, **kw)


def register_plant(name: str, builder: PlantBuilder | None = None, **kw: Any) -> Any:
    """Make ``name`` a plant of scenario files (``[simulation] plant``).

    ``builder(ctx: PlantContext) -> Plant``; usable as a decorator.

    Raises:
        ConfigurationError: for a name taken, or one of the library's plants.
    """
    return PLANTS.register(name, builder, **kw)


def register_surface(name: str, builder: SurfaceBuilder | None = None, **kw: Any) -> Any:
    """Make ``name`` a surface of scenario files (``[surface] type``).

    ``builder(section: SurfaceSection) -> Surface``; usable as a decorator.

    Raises:
        ConfigurationError: for a name taken, or one of the library's surfaces.
    """
    return SURFACES.register(name, builder, **kw)


class _Plugins:
    """What this process has loaded: each plugin once, the installed ones at most once."""

    def __init__(self) -> None:
        self.loaded: dict[str, str] = {}  # the plugin -> where it was named
        self.started = False  # the environment's and the installed ones are loaded


_PLUGINS = _Plugins()
_PACKAGE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _where(exc: BaseException) -> str:
    """The innermost place outside hybridnn and importlib where ``exc`` was raised."""
    frames = [
        f
        for f in traceback.extract_tb(exc.__traceback__)
        if not f.filename.startswith((_PACKAGE, "<frozen"))
    ]
    if not frames:
        return ""
    f = frames[-1]
    return f" (at {f.filename}:{f.lineno}, in {f.name})"


def _failure(exc: BaseException) -> str:
    """What an import raised, and where, in one line."""
    return f"{type(exc).__name__}: {exc}{_where(exc)}"


def _import_file(path: str) -> None:
    """Import a ``.py`` file as the module of its stem (kept in ``sys.modules``)."""
    if not os.path.isfile(path):
        raise PluginError(f"no such file {path}")
    name = os.path.splitext(os.path.basename(path))[0]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise PluginError(f"{path} is not a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise


def load_plugin(plugin: str, origin: str = "--plugin") -> None:
    """Import a plugin once: a module's name (``my_package.controllers``) or a ``.py`` file.

    Its import registers what it brings (``hybridnn.register_controller(...)`` at module
    level). Loading the same plugin again does nothing.

    Args:
        plugin: The module's name, or the path of a ``.py`` file.
        origin: Where it was named, for messages (``--plugin``, ``HYBRIDNN_PLUGINS``).

    Raises:
        PluginError: naming ``origin`` and the plugin: no such module or file, or what its
            import raised and where (a name that shadows one of the library's, say).
    """
    plugin = plugin.strip()
    if plugin in _PLUGINS.loaded:
        return
    try:
        if plugin.endswith(".py"):
            _import_file(plugin)
        else:
            importlib.import_module(plugin)
    except PluginError as exc:
        raise PluginError(f"{origin} {plugin}: {exc}") from exc
    except ModuleNotFoundError as exc:
        if exc.name is not None and (plugin + ".").startswith(exc.name + "."):
            raise PluginError(
                f"{origin} {plugin}: no module named {exc.name!r} (install it, or put its "
                "folder on PYTHONPATH)"
            ) from exc
        raise PluginError(f"{origin} {plugin}: importing it raised {_failure(exc)}") from exc
    except Exception as exc:
        raise PluginError(f"{origin} {plugin}: importing it raised {_failure(exc)}") from exc
    _PLUGINS.loaded[plugin] = origin


def _load_entry_point(entry: importlib.metadata.EntryPoint) -> None:
    """An installed plugin: its module imported, or its function called."""
    key = f"{entry.name} = {entry.value}"
    if key in _PLUGINS.loaded:
        return
    package = getattr(entry.dist, "name", None) or "an installed package"
    try:
        loaded = entry.load()
        if callable(loaded):
            loaded()
    except Exception as exc:
        raise PluginError(
            f"the installed plugin {entry.name!r} of {package} ({PLUGIN_GROUP}: "
            f"{entry.value}) did not load: {_failure(exc)}"
        ) from exc
    _PLUGINS.loaded[key] = PLUGIN_GROUP


def load_plugins() -> tuple[str, ...]:
    """Load, once per process, the plugins of [`PLUGINS_ENV`][] and of [`PLUGIN_GROUP`][].

    Every look-up of a registry calls it first, so the names they register are valid
    wherever a scenario is read, in this process or a worker's.

    Returns:
        The plugins loaded so far, in order (modules, files, ``name = value`` of entry
        points).

    Raises:
        PluginError: for one that does not load (the rest are not tried).
    """
    if not _PLUGINS.started:
        _PLUGINS.started = True
        for plugin in os.environ.get(PLUGINS_ENV, "").split(os.pathsep):
            if plugin.strip():
                load_plugin(plugin, PLUGINS_ENV)
        for entry in importlib.metadata.entry_points(group=PLUGIN_GROUP):
            _load_entry_point(entry)
    return tuple(_PLUGINS.loaded)
