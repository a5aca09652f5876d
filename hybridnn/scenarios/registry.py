"""The names a scenario may give its controller, its plant and its surface, and their builders.

A new controller, plant or surface is one module and one registration; the name is then
valid in a scenario file (``[controller] type``, ``[simulation] plant``, ``[surface]
type``), in ``hybridnn run --set`` and in ``hybridnn compare --controllers``::

    from hybridnn import ControllerContext, register_controller

    @register_controller("my-pd")
    def build(ctx: ControllerContext) -> Controller:
        return MyPD(ctx.robot, ctx.surface, ctx.force, ctx.motion, period=ctx.period)

The library's own entries are registered here by module path and imported when first
built, so this module imports none of them.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic, TypeVar

import numpy as np

from hybridnn.exceptions import ConfigurationError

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


class Registry(Generic[B]):
    """Names and their builders; iterating gives the names, in registration order."""

    def __init__(self, kind: str, builtins: dict[str, str]) -> None:
        """A registry of ``kind`` (for messages) with the library's own entries.

        Args:
            kind: What it holds, e.g. ``"controller"``.
            builtins: Name -> ``"module:function"``, imported when first built.
        """
        self.kind = kind
        self._entries: dict[str, B | str] = dict(builtins)

    def register(self, name: str, builder: B | None = None, *, replace: bool = False) -> Any:
        """Register ``builder`` under ``name`` (or, without a builder, a decorator that does).

        Raises:
            ConfigurationError: for a name that is not a non-empty string, a name already
                taken (unless ``replace``), or a builder that is not callable.
        """
        if not isinstance(name, str) or not name.strip() or name != name.strip():
            raise ConfigurationError(f"a {self.kind} name must be a non-empty word, got {name!r}")
        if name in self._entries and not replace:
            raise ConfigurationError(
                f"a {self.kind} named {name!r} is already registered (replace=True to replace it)"
            )
        if builder is None:

            def decorator(fn: B) -> B:
                self.register(name, fn, replace=replace)
                return fn

            return decorator
        if not callable(builder):
            raise ConfigurationError(f"the builder of {self.kind} {name!r} is not callable")
        self._entries[name] = builder
        return builder

    def unregister(self, name: str) -> None:
        """Remove ``name`` (a test's own entry, say).

        Raises:
            ConfigurationError: for a name not registered.
        """
        self.builder(name)
        del self._entries[name]

    def builder(self, name: str) -> B:
        """The builder registered under ``name``.

        Raises:
            ConfigurationError: for a name not registered, listing those that are.
        """
        if name not in self._entries:
            raise ConfigurationError(f"unknown {self.kind} {name!r}; registered: {', '.join(self)}")
        entry = self._entries[name]
        if isinstance(entry, str):
            module, _, attr = entry.partition(":")
            entry = getattr(importlib.import_module(module), attr)
            self._entries[name] = entry
        return entry  # type: ignore[return-value]

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._entries))

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self)})"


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
    },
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
    """
    return CONTROLLERS.register(name, builder, **kw)


def register_plant(name: str, builder: PlantBuilder | None = None, **kw: Any) -> Any:
    """Make ``name`` a plant of scenario files (``[simulation] plant``).

    ``builder(ctx: PlantContext) -> Plant``; usable as a decorator.
    """
    return PLANTS.register(name, builder, **kw)


def register_surface(name: str, builder: SurfaceBuilder | None = None, **kw: Any) -> Any:
    """Make ``name`` a surface of scenario files (``[surface] type``).

    ``builder(section: SurfaceSection) -> Surface``; usable as a decorator.
    """
    return SURFACES.register(name, builder, **kw)
