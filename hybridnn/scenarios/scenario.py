"""A checked scenario: one typed object per section ([`Scenario`][]), and errors that name a key.

[`blame`][] turns a constructor's error during building into one that names the file
(or the ``--set`` option), the section and the key.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hybridnn.exceptions import ConfigurationError, ScenarioError
from hybridnn.scenarios.config import (
    SECTIONS,
    ControllerSection,
    FaultsSection,
    ForceSection,
    JointsSection,
    MotionSection,
    MujocoSection,
    NetworkSection,
    NullspaceSection,
    RobotSection,
    SimulationSection,
    SurfaceSection,
    TopSection,
)
from hybridnn.scenarios.keys import constructor_kwargs, file_key, file_value
from hybridnn.scenarios.sensor_keys import SensorSection


@dataclass
class Scenario:
    """A checked scenario: one typed object per section, with the defaults filled in.

    Attributes:
        top: The top-level keys ([`TopSection`][]).
        simulation: The ``[simulation]`` section; ``robot``, ``surface``, ``force``,
            ``motion``, ``controller``, ``network``, ``faults``, ``sensor``, ``nullspace``,
            ``joints`` and ``mujoco`` are the other sections, each of its own class
            ([`SECTIONS`][]).
        path: The file it came from (None for a dict).
        base_dir: Folder that relative paths in the scenario start from.
        source: How errors name where the scenario came from (the file's path).
        overrides: ``(section, key) -> "section.key=value"`` for the values set with ``--set``.
        given: The ``(section, key)`` pairs the file or the overrides set (the rest are
            defaults).
    """

    top: TopSection
    simulation: SimulationSection
    robot: RobotSection
    surface: SurfaceSection
    force: ForceSection
    motion: MotionSection
    controller: ControllerSection
    network: NetworkSection
    faults: FaultsSection
    sensor: SensorSection
    nullspace: NullspaceSection
    joints: JointsSection
    mujoco: MujocoSection
    path: Path | None = None
    base_dir: Path = field(default_factory=Path.cwd)
    source: str = "scenario"
    overrides: dict[tuple[str, str], str] = field(default_factory=dict)
    given: set[tuple[str, str]] = field(default_factory=set)

    def section(self, name: str) -> Any:
        """The section named ``name`` in the file (``""``: the top-level keys)."""
        return getattr(self, name or "top")

    @property
    def duration(self) -> float:
        """Simulated time [s]."""
        return self.top.duration

    @property
    def name(self) -> str:
        """The run's label: ``name``, else the file's stem (``"scenario"`` for a dict)."""
        return self.top.name or (self.path.stem if self.path else "scenario")

    def to_dict(self) -> dict[str, Any]:
        """JSON-able copy, keys as the file spells them (the top-level keys at the top)."""
        out: dict[str, Any] = {}
        for name in SECTIONS:
            section = self.section(name)
            values = {
                f.metadata["name"] or f.name: getattr(section, f.name)
                for f in dataclasses.fields(section)
            }
            if name:
                out[name] = values
            else:
                out.update(values)
        return out

    def replace(self, section: str, **values: Any) -> Scenario:
        """A copy with keys of ``section`` changed (by field name), checked again."""
        new = dataclasses.replace(self.section(section), **values)
        return dataclasses.replace(self, **{section or "top": new})

    def where(self, section: str, key: str) -> str:
        """How an error names a key: ``file: [section] key`` or ``--set section.key=...``."""
        return located(self.source, self.overrides, section, key)


def located(source: str, overrides: Mapping[tuple[str, str], str], section: str, key: str) -> str:
    """``--set section.key=value: [section] key`` for an override, else the file's."""
    if (section, key) in overrides:
        return key_place(f"--set {overrides[(section, key)]}", section, key)
    return key_place(source, section, key)


def key_place(source: str, section: str, key: str) -> str:
    """``source: [section] key`` (``source: key`` at the top level)."""
    return f"{source}: [{section}] {key}" if section else f"{source}: {key}"


@contextlib.contextmanager
def blame(scenario: Scenario, *sections: str) -> Iterator[None]:
    """Re-raise a constructor's error inside as a [`ScenarioError`][] naming the key.

    The error's ``param`` is matched against the keys of ``sections``; the message then
    names the file (or the ``--set`` option), the section, the key and its value.
    """
    try:
        yield
    except ScenarioError as exc:
        if str(exc).startswith((scenario.source, "--set")):
            raise
        raise ScenarioError(f"{scenario.source}: {exc}", param=exc.param) from exc
    except ConfigurationError as exc:
        param = exc.param
        for section in sections:
            k = file_key(scenario.section(section), param)
            if k is None:
                continue
            msg = str(exc).removeprefix(f"{param} ")
            value = file_value(scenario.section(section), k)
            shown = " (not given: the derived default)" if value is None else f" = {value!r}"
            raise ScenarioError(f"{scenario.where(section, k)}{shown}: {msg}", param=k) from exc
        names = ", ".join(f"[{s}]" if s else "(top level)" for s in sections)
        raise ScenarioError(f"{scenario.source}: {names}: {exc}") from exc


def section_kwargs(
    scenario: Scenario, section: str, *, exclude: tuple[str, ...] = ()
) -> dict[str, Any]:
    """The section's values by constructor parameter name (the fields not excluded)."""
    return constructor_kwargs(scenario.section(section), exclude=exclude)
