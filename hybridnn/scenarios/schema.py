"""Scenario files: the keys, their types and meanings, and the checks on load.

:data:`SCHEMA` lists every key of a scenario file with its type, default and meaning;
:func:`load_scenario` reads a TOML file (with ``section.key=value`` overrides),
:func:`parse_scenario` checks a dict, and :func:`schema_markdown` renders the key table of
the README. Building and running a scenario is :mod:`hybridnn.scenarios.build`.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hybridnn.control.hybrid import COMPENSATORS
from hybridnn.exceptions import ScenarioError
from hybridnn.model.terms import TASK_DIMS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

NUM = (int, float)
VEC = "vector"
_REQUIRED = object()

#: section -> key -> (type, default, meaning). ``_REQUIRED`` marks required keys.
SCHEMA: dict[str, dict[str, tuple[Any, Any, str]]] = {
    "": {
        "duration": (NUM, _REQUIRED, "simulated time [s]"),
        "name": (str, "", "a label for the run"),
        "settle": (NUM, 1.0, "RMS and max errors in metrics.json are taken after this time [s]"),
    },
    "simulation": {
        "dt": (NUM, 1e-3, "integration step [s]"),
        "mode": (str, "continuous", '"continuous" (controller in every RK4 stage) or "sampled"'),
        "control_period": (NUM, None, 'control period in "sampled" mode [s] (default: dt)'),
        "max_torque": (NUM, 1e5, "a run whose torque exceeds this stops as failed [N m]"),
        "max_weight_norm": (NUM, 1e6, "a run whose network weights exceed this stops as failed"),
    },
    "robot": {
        "name": (str, None, "example-robot-data arm (panda, ur5, xarm7, z1, kinova, ...)"),
        "urdf": (
            str,
            None,
            "URDF path, relative to the scenario file; or 'two_link_planar', "
            "'three_link_planar' for the shipped arms",
        ),
        "frame": (str, _REQUIRED, "end-effector frame"),
        "task": (str, "position", '"planar", "position" or "pose"'),
        "locked_joints": (list, [], "joints locked at their neutral (or reference) value"),
        "q0": (VEC, None, "start configuration; found by inverse kinematics if omitted"),
        "ik_seed": (
            VEC,
            None,
            "first guess for that inverse kinematics (default: the arm's reference posture)",
        ),
        "gravity": (VEC, None, "gravity [m/s^2]; (0, 0, -9.81) or (0, -9.8, 0) for planar arms"),
    },
    "surface": {
        "type": (str, "plane", 'only "plane"'),
        "point": (VEC, _REQUIRED, "a point of the undeformed surface [m]"),
        "normal": (VEC, _REQUIRED, "direction the tool pushes into the surface (normalised)"),
        "stiffness": (NUM, _REQUIRED, "surface stiffness [N/m]"),
    },
    "force": {
        "desired": (NUM, _REQUIRED, "mean desired force [N]"),
        "amplitude": (NUM, 0.0, "Fd = desired + amplitude sin(omega t + phase) [N]"),
        "omega": (NUM, 1.0, "angular frequency of the force profile [rad/s]"),
        "phase": (NUM, 0.0, "phase of the force profile [rad]"),
    },
    "motion": {
        "type": (str, "hold", '"hold", "line", "circle" or "exponential"'),
        "start": (
            VEC,
            None,
            "path start on the surface [m]; default: the reference "
            "posture's tool point projected on the surface",
        ),
        "direction": (VEC, None, "line: direction (projected on the surface)"),
        "speed": (NUM, None, "line: speed [m/s]"),
        "end": (VEC, None, "line: end point (with time) [m]"),
        "time": (NUM, None, "line: time to reach end [s]"),
        "center": (VEC, None, "circle: centre [m] (default: start - radius * axis)"),
        "radius": (NUM, None, "circle: radius [m]"),
        "period": (NUM, None, "circle: time of one turn [s]"),
        "axis": (
            VEC,
            None,
            "circle: in-plane direction from centre to start (default: "
            "world x projected on the surface)",
        ),
        "target": (VEC, None, "exponential: point approached [m]"),
        "rate": (NUM, 1.0, "exponential: inverse time constant [1/s]"),
        "ramp": (NUM, 0.2, "line and circle: time constant of the smooth start [s]"),
    },
    "controller": {
        "lambda": (NUM, 100.0, "lambda of Eq. (25) [1/s]"),
        "kd": ((int, float, list), 200.0, "Kd of Eq. (28): scalar or one value per joint"),
        "kd_inertia": (
            NUM,
            None,
            "if set, Kd = kd_inertia * M(q0) [1/s]: the same decay "
            "rate of r for light and heavy joints (overrides kd)",
        ),
        "compensator": (str, "nn", '"known", "nominal", "nn" or "nominal-nn"'),
        "mass_scale": (NUM, 1.0, "nominal model: all masses and inertias times this"),
        "link_scales": (dict, {}, "nominal model: per-link mass factors"),
        "nominal_urdf": (
            str,
            None,
            "nominal model from another URDF (relative path, or "
            "'two_link_planar_incorrect' for the paper's wrong model)",
        ),
        "damping_threshold": (NUM, 0.02, "smallest singular value of J below which J+ is damped"),
        "max_damping": (NUM, 0.02, "damping at a singularity"),
        "torque_limit": (
            (int, float, list, str),
            None,
            "saturate the torques: a number, one "
            'per joint, or "urdf" for the URDF effort limits [N m]',
        ),
        "force_filter": (NUM, None, 'low-pass cutoff on the measured force [Hz] ("sampled" mode)'),
        "stiffness_scale": (
            NUM,
            1.0,
            "the controller's surface stiffness is the true one "
            "times this (Assumption 2 broken when != 1)",
        ),
    },
    "network": {
        "hidden": (int, 5, "hidden units"),
        "fw": (NUM, 100.0, "output-layer learning rate Fw"),
        "gv": (NUM, 100.0, "input-layer learning rate Gv"),
        "init_scale": (NUM, 0.0, "std of the initial input weights (0: all zero, the paper)"),
        "seed": (int, 0, "seed of the initial weights"),
        "law": (str, "paper", '"paper" (Eq. 38), "sigma" or "e" (sigma- or e-modification)'),
        "kappa": (NUM, 0.0, "leakage gain of the sigma- or e-modification"),
        "max_norm": (NUM, None, "bound on each weight matrix's Frobenius norm (projection)"),
        "output_scale": (
            str,
            "none",
            '"none" (the paper) or "inertia": h_hat = M(q0) W^T sigma, '
            "the same learning rate on light and heavy joints",
        ),
    },
    "faults": {
        "start_offset": (NUM, 0.0, "start this far off the surface (free-space approach) [m]"),
        "force_noise": (NUM, 0.0, "std of white noise on the measured force [N]"),
        "force_bias": (NUM, 0.0, "constant offset of the measured force [N]"),
        "seed": (int, 0, "seed of the sensor noise"),
        "step_time": (NUM, None, "the surface steps away at this time [s]"),
        "step_duration": (NUM, 0.0, "... for this long [s]"),
        "step_distance": (NUM, 0.0, "... by this distance along its normal [m]"),
        "surface_half_size": (
            NUM,
            None,
            "half side of a square surface around its point [m]; no contact off its edge",
        ),
        "payload_mass": (NUM, 0.0, "point mass added at the tool [kg]"),
        "payload_time": (NUM, 0.0, "... at this time [s]"),
    },
    "nullspace": {
        "gain": (NUM, 0.0, "posture gain k of qd' = -k (q - q_rest) [1/s]"),
        "rest": (VEC, None, "rest posture (default: the start configuration)"),
    },
}


@dataclass
class Scenario:
    """A checked scenario: one dict per section, with the defaults filled in.

    Attributes:
        sections: Section name (``""`` for top-level keys) -> key -> value.
        path: The file it came from (None for a dict).
    """

    sections: dict[str, dict[str, Any]]
    path: Path | None = None
    base_dir: Path = field(default_factory=Path.cwd)

    def __getitem__(self, section: str) -> dict[str, Any]:
        return self.sections[section]

    @property
    def duration(self) -> float:
        """Simulated time [s]."""
        return float(self.sections[""]["duration"])

    def to_dict(self) -> dict[str, Any]:
        """JSON-able copy (the top-level keys at the top)."""
        out: dict[str, Any] = dict(self.sections[""])
        out.update({k: dict(v) for k, v in self.sections.items() if k})
        return out


def _where(source: str, section: str, key: str) -> str:
    return f"{source}: [{section}] {key}" if section else f"{source}: {key}"


def _check_value(source: str, section: str, key: str, value: Any, kind: Any) -> Any:
    where = _where(source, section, key)
    if kind is VEC:
        if not isinstance(value, list) or not all(
            isinstance(v, NUM) and not isinstance(v, bool) for v in value
        ):
            raise ScenarioError(f"{where} = {value!r}: expected a list of numbers")
        if not all(math.isfinite(v) for v in value):
            raise ScenarioError(f"{where} = {value!r}: entries must be finite")
        return [float(v) for v in value]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if isinstance(value, bool) or not isinstance(value, kinds):
        names = {
            int: "a number",
            float: "a number",
            str: "a string",
            list: "a list",
            dict: "a table",
        }
        wanted = " or ".join(dict.fromkeys(names.get(k, k.__name__) for k in kinds))
        if kinds == (int,):
            wanted = "an integer"
        raise ScenarioError(f"{where} = {value!r}: expected {wanted}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ScenarioError(f"{where} = {value!r}: must be finite")
    return value


def parse_scenario(
    data: Mapping[str, Any], source: str = "scenario", base_dir: Path | None = None
) -> Scenario:
    """Check a scenario given as a dict (the parsed TOML) and fill in the defaults.

    Raises:
        ScenarioError: naming the file, the key, its value and what is allowed.
    """
    sections: dict[str, dict[str, Any]] = {name: {} for name in SCHEMA}
    for key, value in data.items():
        if isinstance(value, dict):
            if key not in SCHEMA or key == "":
                allowed = ", ".join(f"[{s}]" for s in SCHEMA if s)
                raise ScenarioError(f"{source}: unknown section [{key}]; sections: {allowed}")
            spec = SCHEMA[key]
            for sub, subval in value.items():
                if sub not in spec:
                    raise ScenarioError(
                        f"{_where(source, key, sub)} = {subval!r}: unknown key; "
                        f"allowed: {', '.join(spec)}"
                    )
                sections[key][sub] = _check_value(source, key, sub, subval, spec[sub][0])
        else:
            spec = SCHEMA[""]
            if key not in spec:
                allowed = ", ".join(spec) + ", " + ", ".join(f"[{s}]" for s in SCHEMA if s)
                raise ScenarioError(f"{source}: {key} = {value!r}: unknown key; allowed: {allowed}")
            sections[""][key] = _check_value(source, "", key, value, spec[key][0])
    for name, spec in SCHEMA.items():
        for key, (_, default, _) in spec.items():
            if key in sections[name]:
                continue
            if default is _REQUIRED:
                if name in ("force", "surface", "robot", "") or sections[name]:
                    raise ScenarioError(f"{_where(source, name, key)} is required")
                continue
            sections[name][key] = default
    _check_semantics(sections, source)
    return Scenario(sections, None, base_dir or Path.cwd())


def _check_semantics(s: dict[str, dict[str, Any]], source: str) -> None:
    def fail(section: str, key: str, msg: str) -> None:
        raise ScenarioError(f"{_where(source, section, key)} = {s[section].get(key)!r}: {msg}")

    if s[""]["duration"] <= 0:
        fail("", "duration", "must be > 0")
    r = s["robot"]
    if (r["name"] is None) == (r["urdf"] is None):
        raise ScenarioError(f"{source}: [robot] needs exactly one of name or urdf")
    if r["task"] not in TASK_DIMS:
        fail("robot", "task", f"allowed: {', '.join(TASK_DIMS)}")
    if s["surface"]["type"] != "plane":
        fail("surface", "type", 'allowed: "plane"')
    if s["surface"]["stiffness"] <= 0:
        fail("surface", "stiffness", "must be > 0")
    n = s["surface"]["normal"]
    if len(n) not in (2, 3) or float(np.linalg.norm(n)) < 1e-12:
        fail("surface", "normal", "must be a non-zero 2- or 3-vector")
    if len(s["surface"]["point"]) not in (2, 3):
        fail("surface", "point", "must be a 2- or 3-vector")
    c = s["controller"]
    if c["compensator"] not in COMPENSATORS:
        fail("controller", "compensator", f"allowed: {', '.join(COMPENSATORS)}")
    for key in ("lambda", "mass_scale"):
        if c[key] <= 0:
            fail("controller", key, "must be > 0")
    kd = c["kd"]
    if (isinstance(kd, list) and any(not isinstance(v, NUM) or v <= 0 for v in kd)) or (
        not isinstance(kd, list) and kd <= 0
    ):
        fail("controller", "kd", "must be > 0 (a number or one number per joint)")
    for key in ("damping_threshold", "max_damping"):
        if c[key] < 0:
            fail("controller", key, "must be >= 0")
    m = s["motion"]
    kinds = ("hold", "line", "circle", "exponential")
    if m["type"] not in kinds:
        fail("motion", "type", f"allowed: {', '.join(kinds)}")
    if m["type"] == "line":
        by_speed = m["direction"] is not None and m["speed"] is not None
        by_end = m["end"] is not None and m["time"] is not None
        if by_speed == by_end:
            raise ScenarioError(
                f"{source}: [motion] a line needs direction and speed, or end and time"
            )
    if m["type"] == "circle" and (m["radius"] is None or m["period"] is None):
        raise ScenarioError(f"{source}: [motion] a circle needs radius and period")
    if m["type"] == "exponential" and m["target"] is None:
        raise ScenarioError(f"{source}: [motion] an exponential approach needs target")
    for key in ("speed", "time", "radius", "period", "rate"):
        if m[key] is not None and m[key] <= 0 and not (key == "speed" and m[key] == 0):
            fail("motion", key, "must be > 0")
    net = s["network"]
    if net["hidden"] < 1:
        fail("network", "hidden", "must be >= 1")
    for key in ("fw", "gv"):
        if net[key] <= 0:
            fail("network", key, "must be > 0")
    if net["init_scale"] < 0:
        fail("network", "init_scale", "must be >= 0")
    if s["nullspace"]["gain"] < 0:
        fail("nullspace", "gain", "must be >= 0")
    if net["law"] not in ("paper", "sigma", "e"):
        fail("network", "law", 'allowed: "paper", "sigma", "e"')
    if net["output_scale"] not in ("none", "inertia"):
        fail("network", "output_scale", 'allowed: "none", "inertia"')
    if net["kappa"] < 0:
        fail("network", "kappa", "must be >= 0")
    if net["max_norm"] is not None and net["max_norm"] <= 0:
        fail("network", "max_norm", "must be > 0")
    lim = c["torque_limit"]
    if isinstance(lim, str) and lim != "urdf":
        fail("controller", "torque_limit", 'a number, a list of numbers, or "urdf"')
    if isinstance(lim, list) and any(not isinstance(x, NUM) or x <= 0 for x in lim):
        fail("controller", "torque_limit", "every entry must be a number > 0")
    if isinstance(lim, NUM) and lim <= 0:
        fail("controller", "torque_limit", "must be > 0")
    if c["force_filter"] is not None and c["force_filter"] <= 0:
        fail("controller", "force_filter", "must be > 0")
    if c["stiffness_scale"] <= 0:
        fail("controller", "stiffness_scale", "must be > 0")
    f = s["faults"]
    for key in (
        "start_offset",
        "force_noise",
        "step_duration",
        "step_distance",
        "payload_mass",
        "payload_time",
    ):
        if f[key] < 0:
            fail("faults", key, "must be >= 0")
    if f["surface_half_size"] is not None and f["surface_half_size"] <= 0:
        fail("faults", "surface_half_size", "must be > 0")
    for key in ("max_torque", "max_weight_norm"):
        if s["simulation"][key] <= 0:
            fail("simulation", key, "must be > 0")
    sim = s["simulation"]
    if sim["mode"] not in ("continuous", "sampled"):
        fail("simulation", "mode", 'allowed: "continuous", "sampled"')
    if sim["dt"] <= 0:
        fail("simulation", "dt", "must be > 0")


def parse_override(text: str) -> tuple[str, str, Any]:
    """``"section.key=value"`` (value in TOML syntax, else a string) as a triple.

    Raises:
        ScenarioError: if the text is not of that form.
    """
    name, sep, raw = text.partition("=")
    if not sep or not name.strip():
        raise ScenarioError(f"override {text!r}: expected SECTION.KEY=VALUE or KEY=VALUE")
    section, _, key = name.strip().rpartition(".")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return section, key, value


def load_scenario(path: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Read and check a scenario file, with ``section.key=value`` overrides applied first.

    Raises:
        ScenarioError: for a missing file, a TOML syntax error, or a bad key or value.
    """
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"scenario file not found: {path}")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a text file: {exc}") from exc
    for text in overrides or []:
        section, key, value = parse_override(text)
        if section:
            table = data.setdefault(section, {})
            if not isinstance(table, dict):
                raise ScenarioError(f"override {text!r}: {section} is not a section")
            table[key] = value
        else:
            data[key] = value
    scenario = parse_scenario(data, str(path), path.resolve().parent)
    scenario.path = path
    return scenario


def schema_markdown() -> str:
    """The key reference of the README, generated from :data:`SCHEMA`."""
    lines = ["| section | key | type | default | meaning |", "|---|---|---|---|---|"]
    for section, keys in SCHEMA.items():
        for key, (kind, default, meaning) in keys.items():
            tname = {
                VEC: "list of numbers",
                NUM: "number",
                dict: "table",
                list: "list of strings",
                str: "string",
                int: "integer",
            }.get(kind, "number or list of numbers")
            if default is _REQUIRED:
                dflt = "**required**"
            elif default is None:
                dflt = "-"
            else:
                dflt = f"`{default!r}`".replace("'", '"')
            sec = f"[{section}]" if section else "(top level)"
            lines.append(f"| {sec} | `{key}` | {tname} | {dflt} | {meaning.replace('|', '/')} |")
    return "\n".join(lines) + "\n"
