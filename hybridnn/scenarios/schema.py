"""Scenario files: the key table derived from `hybridnn.scenarios.config`, and loading.

[`SCHEMA`][] lists every key with its types, default, meaning and choices, derived from
the configuration classes; [`load_scenario`][] reads a TOML file (with ``--set``-style
``section.key=value`` overrides), [`parse_scenario`][] checks a dict (types, names,
required keys, keys that go together), [`schema_markdown`][] renders the docs' key
table, and [`blame`][hybridnn.scenarios.scenario.blame] turns a constructor's error during building
into one that names the file (or the ``--set`` option), the section and the key.
"""

from __future__ import annotations

import math
import sys
import types
import typing
from collections.abc import Collection, Mapping
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import Any

from hybridnn.control.hybrid import USES_NETWORK
from hybridnn.exceptions import ConfigurationError, ScenarioError
from hybridnn.scenarios.config import (
    SECTIONS,
)
from hybridnn.scenarios.keys import file_key
from hybridnn.scenarios.scenario import Scenario, key_place, located

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_KIND_NAMES = {
    "boolean": "true or false",
    "number": "a number",
    "integer": "an integer",
    "string": "a string",
    "vector": "a list of numbers",
    "matrix": "a list of lists of numbers",
    "strings": "a list of strings",
    "table": "a table of numbers",
}


@dataclass(frozen=True)
class KeySpec:
    """One key of a scenario file.

    Attributes:
        name: The key as written in the file.
        kinds: What it may be: ``boolean``, ``number``, ``integer``, ``string``,
            ``vector``, ``strings`` or ``table``.
        optional: Whether it may be left unset (``None``).
        default: Its default, or `dataclasses.MISSING` if required.
        meaning: One line for the docs.
        choices: The names it may take, if a closed set.
        param: The constructor parameter it feeds.
        field: Its attribute in the section's object (``lam`` for ``lambda``).
    """

    name: str
    kinds: tuple[str, ...]
    optional: bool
    default: Any
    meaning: str
    choices: Collection[str] | None
    param: str
    field: str


def _kinds(tp: Any) -> tuple[tuple[str, ...], bool]:
    """The TOML kinds of a field annotation, and whether it admits None."""
    args = typing.get_args(tp) if isinstance(tp, types.UnionType) else (tp,)
    kinds = []
    for a in args:
        if a is type(None):
            continue
        origin, inner = typing.get_origin(a), typing.get_args(a)
        if a is bool:
            kinds.append("boolean")
        elif a is float:
            kinds.append("number")
        elif a is int:
            kinds.append("integer")
        elif a is str or origin is typing.Literal:
            kinds.append("string")
        elif origin is list and inner and typing.get_origin(inner[0]) is list:
            kinds.append("matrix")
        elif origin is list:
            kinds.append("strings" if inner == (str,) else "vector")
        elif origin is dict:
            kinds.append("table")
        else:  # pragma: no cover - a config class with an unsupported annotation
            raise TypeError(f"unsupported annotation {a!r}")
    return tuple(kinds), type(None) in args


def _specs(cls: type) -> dict[str, KeySpec]:
    hints = typing.get_type_hints(cls)
    out = {}
    for f in fields(cls):
        kinds, optional = _kinds(hints[f.name])
        default = f.default if f.default_factory is MISSING else f.default_factory()
        name = f.metadata["name"] or f.name
        out[name] = KeySpec(
            name,
            kinds,
            optional,
            default,
            f.metadata["meaning"],
            f.metadata["choices"],
            f.metadata["param"] or name,
            f.name,
        )
    return out


#: Section (``""`` for top-level keys) -> key -> [`KeySpec`][].
SCHEMA: dict[str, dict[str, KeySpec]] = {name: _specs(cls) for name, cls in SECTIONS.items()}


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _is_numbers(value: Any) -> bool:
    return isinstance(value, list) and all(_is_number(v) for v in value)


#: Whether a TOML value is of a kind.
_FITS: dict[str, Any] = {
    "boolean": lambda v: isinstance(v, bool),
    "number": _is_number,
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "string": lambda v: isinstance(v, str),
    "vector": _is_numbers,
    "matrix": lambda v: isinstance(v, list) and bool(v) and all(_is_numbers(r) for r in v),
    "strings": lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v),
    "table": lambda v: isinstance(v, dict) and all(_is_number(x) for x in v.values()),
}


def _fits(kind: str, value: Any) -> bool:
    return bool(_FITS[kind](value))


def _check_value(where: str, spec: KeySpec, value: Any) -> Any:
    kind = next((k for k in spec.kinds if _fits(k, value)), None)
    if kind is None:
        wanted = " or ".join(_KIND_NAMES[k] for k in spec.kinds)
        raise ScenarioError(f"{where} = {value!r}: expected {wanted}", param=spec.name)
    numbers = [value] if kind == "number" else value if kind == "vector" else []
    if not all(math.isfinite(v) for v in numbers):
        what = "must be finite" if kind == "number" else "entries must be finite"
        raise ScenarioError(f"{where} = {value!r}: {what}", param=spec.name)
    if spec.choices is not None and value not in spec.choices:
        raise ScenarioError(
            f"{where} = {value!r}: allowed: {', '.join(spec.choices)}", param=spec.name
        )
    return [float(v) for v in value] if kind == "vector" else value


def parse_scenario(
    data: Mapping[str, Any],
    source: str = "scenario",
    base_dir: Path | None = None,
    overrides: Mapping[tuple[str, str], str] | None = None,
) -> Scenario:
    """Check a scenario given as a dict (the parsed TOML) and fill in the defaults.

    Args:
        data: The parsed TOML.
        source: How errors name it (the file's path).
        base_dir: Folder that relative paths start from (the working folder if omitted).
        overrides: ``(section, key) -> "section.key=value"`` for the ``--set`` values.

    Raises:
        ScenarioError: naming the file (or the ``--set`` option), the key, its value and
            what is allowed.
    """
    overrides = dict(overrides or {})

    def where(section: str, k: str) -> str:
        return located(source, overrides, section, k)

    values, keys_given = _collect(data, source, overrides)
    for section, spec in SCHEMA.items():
        for k, s in spec.items():
            if s.default is MISSING and s.field not in values[section]:
                raise ScenarioError(f"{key_place(source, section, k)} is required")
    made = {
        name or "top": _make(SECTIONS[name], name, values[name], where, source) for name in SCHEMA
    }
    scenario = Scenario(
        **made,
        base_dir=base_dir or Path.cwd(),
        source=source,
        overrides=overrides,
        given=keys_given,
    )
    _check_across(scenario)
    return scenario


def _collect(
    data: Mapping[str, Any], source: str, overrides: Mapping[tuple[str, str], str]
) -> tuple[dict[str, dict[str, Any]], set[tuple[str, str]]]:
    """Each section's checked values by field, and the ``(section, key)`` pairs given."""
    values: dict[str, dict[str, Any]] = {name: {} for name in SCHEMA}
    keys_given: set[tuple[str, str]] = set()
    for name, value in data.items():
        section, items = (name, value) if isinstance(value, dict) else ("", {name: value})
        if section not in SCHEMA or (section == "" and isinstance(value, dict)):
            _unknown_section(name, source, overrides)
        spec = SCHEMA[section]
        for k, v in items.items():
            where = located(source, overrides, section, k)
            if k not in spec:
                allowed = ", ".join(spec)
                if section == "":
                    allowed += ", " + ", ".join(f"[{s}]" for s in SCHEMA if s)
                raise ScenarioError(f"{where} = {v!r}: unknown key; allowed: {allowed}")
            values[section][spec[k].field] = _check_value(where, spec[k], v)
            keys_given.add((section, k))
    return values, keys_given


def _unknown_section(name: str, source: str, overrides: Mapping[tuple[str, str], str]) -> None:
    """Refuse a section the schema does not have, naming the ``--set`` option it came from."""
    allowed = ", ".join(f"[{s}]" for s in SCHEMA if s)
    origin = next((o for (sec, _), o in overrides.items() if sec == name), None)
    place = f"--set {origin}" if origin else source
    raise ScenarioError(f"{place}: unknown section [{name}]; sections: {allowed}")


def _make(cls: type, section: str, values: dict[str, Any], where: Any, source: str) -> Any:
    """The section's object; a check it makes names the key it refuses."""
    try:
        return cls(**values)
    except ConfigurationError as exc:
        k = file_key(cls, exc.param)
        if k is None:
            place = f"[{section}]" if section else "(top level)"
            raise ScenarioError(f"{source}: {place} {exc}") from exc
        msg = str(exc).removeprefix(f"{exc.param} ")
        value = values.get(SCHEMA[section][k].field, SCHEMA[section][k].default)
        raise ScenarioError(f"{where(section, k)} = {value!r}: {msg}", param=k) from exc


def _check_across(scenario: Scenario) -> None:
    """The rules that join keys of two sections."""
    if scenario.faults.link().active and scenario.simulation.mode != "sampled":
        key = "miss_rate" if scenario.faults.miss_rate > 0 else "command_delay"
        raise ScenarioError(
            f"{scenario.where('faults', key)}: missed and late control cycles need "
            '[simulation] mode = "sampled" (continuous time has no cycles)',
            param=key,
        )
    weights, compensator = scenario.network.weights, scenario.controller.compensator
    if weights is not None and compensator not in USES_NETWORK:
        raise ScenarioError(
            f"{scenario.where('network', 'weights')} = {weights!r}: the compensator "
            f"{compensator!r} has no network to start from them",
            param="weights",
        )
    _check_wrist(scenario)
    rate = scenario.controller.torque_rate_limit
    if scenario.simulation.mode == "continuous" and rate not in ("urdf", "none"):
        raise ScenarioError(
            f"{scenario.where('controller', 'torque_rate_limit')} = {rate!r}: a torque-rate "
            'limit needs [simulation] mode = "sampled" (it limits the change from one control '
            'period to the next); use "none"',
            param="torque_rate_limit",
        )


#: The [faults] keys of the contact-force sensor, which a wrist sensor replaces.
_FORCE_SENSOR_KEYS = ("force_noise", "force_bias", "wrench_sensor", "sensor_delay", "sensor_range")


def _check_wrist(scenario: Scenario) -> None:
    """A wrist sensor is a plant's of the library, sampled, in place of the [faults] sensor."""
    if not scenario.sensor.wrist:
        return
    where = scenario.where("sensor", "type")
    sim = scenario.simulation
    if sim.mode != "sampled" or sim.plant not in ("pinocchio", "mujoco"):
        raise ScenarioError(
            f'{where} = "wrist": a wrist sensor needs [simulation] mode = "sampled" and the '
            f"built-in or the MuJoCo plant (got mode = {sim.mode!r}, plant = {sim.plant!r})",
            param="type",
        )
    given = [k for k in _FORCE_SENSOR_KEYS if ("faults", k) in scenario.given]
    if given:
        raise ScenarioError(
            f'{where} = "wrist": [faults] {", ".join(given)} describe the other sensor; give '
            "the wrist sensor's noise, offset and range in [sensor]",
            param="type",
        )


def parse_override(text: str) -> tuple[str, str, Any]:
    """``"section.key=value"`` (value in TOML syntax, else a string) as a triple.

    Raises:
        ScenarioError: if the text is not of that form.
    """
    name, sep, raw = text.partition("=")
    if not sep or not name.strip():
        raise ScenarioError(f"--set {text!r}: expected SECTION.KEY=VALUE or KEY=VALUE")
    section, _, k = name.strip().rpartition(".")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return section, k, value


def load_scenario(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Read and check a scenario file, with ``section.key=value`` overrides applied first.

    Args:
        path: The TOML file.
        overrides: ``--set``-style ``section.key=value`` strings (a list).

    Raises:
        ScenarioError: for a missing file, a TOML syntax error, or a bad key or value.
    """
    if not isinstance(path, str | Path):
        raise ScenarioError(f"scenario path must be a str or Path, got {type(path).__name__}")
    if isinstance(overrides, str):
        raise ScenarioError(f"overrides must be a list of strings, got the string {overrides!r}")
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"scenario file not found: {path}")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a text file: {exc}") from exc
    origin: dict[tuple[str, str], str] = {}
    for text in overrides:
        section, k, value = parse_override(text)
        if section:
            table = data.setdefault(section, {})
            if not isinstance(table, dict):
                raise ScenarioError(f"--set {text}: {section} is not a section")
            table[k] = value
        else:
            data[k] = value
        origin[(section, k)] = text.strip()
    scenario = parse_scenario(data, str(path), path.resolve().parent, origin)
    scenario.path = path
    return scenario


def schema_markdown() -> str:
    """The key reference of the docs, generated from [`SCHEMA`][]."""
    lines = ["| section | key | type | default | meaning |", "|---|---|---|---|---|"]
    for section, keys in SCHEMA.items():
        for k, s in keys.items():
            tname = " or ".join(
                _KIND_NAMES[x].removeprefix("a ").removeprefix("an ") for x in s.kinds
            )
            if s.default is MISSING:
                dflt = "**required**"
            elif s.default is None:
                dflt = "-"
            else:
                dflt = f"`{s.default!r}`".replace("'", '"')
            meaning = s.meaning.replace("|", "/")
            if s.choices:
                meaning += " (one of: " + ", ".join(f"`{c}`" for c in s.choices) + ")"
            sec = f"[{section}]" if section else "(top level)"
            lines.append(f"| {sec} | `{k}` | {tname} | {dflt} | {meaning} |")
    return "\n".join(lines) + "\n"
