"""The board: every force controller of the library on the same cells, from one command.

``python benchmarks/board.py`` runs each controller (the paper's with the library's
defaults, the two textbook baselines and the five anchor laws of ``docs/anchors.md``) with
the gains frozen in ``benchmarks/board_gains.json`` (made by ``benchmarks/tune_board.py`` on
scenarios that are none of these cells) on each cell: the panda holding 10 N on a table
(the base cell) and the base cell with one thing changed (the surface, its stiffness, the
stiffness the controller is told, friction, the nominal model, joint friction the model
lacks, an approach from free space, the plant, the arm). Each run goes through the same
``run_controller`` as ``hybridnn compare`` (the scenario's plant, sampled at 1 kHz, RK4,
the default limits: the force bound 1.5 Fd, the efforts, the joint ranges; the baselines
inside the paper's controller's envelope). The -3 dB force bandwidth comes from the base
cell with ``Fd = 10 + 1 sin(2 pi f t)`` N at a few frequencies.

Writes ``benchmarks/board.json``, ``docs/images/board.png`` and prints the Markdown table
of ``docs/board.md``. ``--executor dask|ray`` runs the cells on hybridnn's Dask or Ray
executor (``hybridnn.studies.executors``), ``local`` (the default) on a process pool.
"""

from __future__ import annotations

import argparse
import copy
import functools
import json
import math
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor, Future, as_completed
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
GAINS_FILE = HERE / "board_gains.json"
OUT_JSON = HERE / "board.json"
OUT_FIGURE = ROOT / "docs" / "images" / "board.png"

#: The controllers on the board, the one under test first.
CONTROLLERS = (
    "hybridnn",
    "raibert-craig",
    "impedance",
    "admittance",
    "fzi-force",
    "fzi-compliance",
    "franka-force",
    "osc",
)
#: The registered name under which a controller is built with its frozen gains.
TUNED = "board-tuned"
#: The desired force [N] and the run's lengths [s]: the RMS is taken over the last second.
FORCE, DURATION, SETTLE = 10.0, 2.0, 1.0
#: The bandwidth's sinusoid: amplitude [N], frequencies [Hz], periods measured, lead-in [s].
SINE_AMPLITUDE, FREQUENCIES, PERIODS, LEAD_IN = 1.0, (1.0, 3.0, 10.0, 30.0, 60.0), 2, 0.5
#: A gain at or below this is past the -3 dB point (at or above its inverse, past +3 dB).
MINUS_3DB = 10.0 ** (-3.0 / 20.0)

#: The base cell: the panda holds 10 N on a 1e4 N/m table and traces a 5 cm circle at
#: 10 cm/s, its tool perpendicular to the table; the library's defaults (the URDF as the
#: nominal model plus the network) and the default force bound.
BASE: dict[str, Any] = {
    "name": "board",
    "duration": DURATION,
    "settle": SETTLE,
    "robot": {
        "name": "panda",
        "frame": "panda_hand_tcp",
        "task": "pose",
        "locked_joints": ["panda_finger_joint1", "panda_finger_joint2"],
    },
    "surface": {
        "point": [0.0, 0.0, 0.45],
        "normal": [0.0, 0.0, -1.0],
        "center": [0.3, 0.0, 0.45],
        "size": [0.4, 0.4],
        "stiffness": 1e4,
    },
    "force": {"desired": FORCE},
    "motion": {"type": "circle", "radius": 0.05, "period": math.pi},
    "nullspace": {"gain": 1.0},
}

_TILT = math.radians(20.0)
_SPHERE = {
    "surface": {
        "type": "sphere",
        "center": [0.45, 0.0, 0.25],
        "radius": 0.15,
        "point": None,
        "normal": None,
        "size": None,
    },
    "motion": {"type": "surface", "coords": [1.3, 0.0], "coord_rates": [0.0, 2.4935]},
    "robot": {"task": "position"},
}
_UR5 = {
    "robot": {
        "name": "ur5",
        "frame": "tool0",
        "task": "pose",
        "locked_joints": [],
        "ik_seed": [0.0, -1.57, 1.57, -1.57, -1.57, 0.0],
    },
    "surface": {"point": [0.5, 0.0, 0.35], "center": [0.5, 0.0, 0.35], "size": [0.4, 0.4]},
}

#: The cells: name -> (what changes, the changes to the base cell's sections).
CELLS: dict[str, tuple[str, dict[str, Any]]] = {
    "base": ("the panda, 10 N on a 1e4 N/m table, a 5 cm circle at 10 cm/s, from rest", {}),
    "tilted": (
        "the table tilted 20 deg about y (through the plate's centre)",
        {
            "surface": {
                "point": [0.3, 0.0, 0.45],
                "normal": [math.sin(_TILT), 0.0, -math.cos(_TILT)],
            }
        },
    ),
    "sphere": (
        "a ball of radius 0.15 m, a 4 cm circle of latitude 74.5 deg at 10 cm/s (position task)",
        _SPHERE,
    ),
    "k 1e3": ("surface stiffness 1e3 N/m", {"surface": {"stiffness": 1e3}}),
    "k 1e5": ("surface stiffness 1e5 N/m", {"surface": {"stiffness": 1e5}}),
    "told 0.3 k": (
        "the controller told 0.3 x the stiffness",
        {"controller": {"stiffness_scale": 0.3}},
    ),
    "told 3 k": ("the controller told 3 x the stiffness", {"controller": {"stiffness_scale": 3.0}}),
    "mu 0.3": ("Coulomb friction 0.3 on the table", {"surface": {"friction": 0.3}}),
    "model 0.7": ("the nominal model 30 % light", {"controller": {"mass_scale": 0.7}}),
    "model 1.2": ("the nominal model 20 % heavy", {"controller": {"mass_scale": 1.2}}),
    "coulomb 1": (
        "joint Coulomb friction 1 N m the model lacks",
        {"joints": {"friction": 1.0}},
    ),
    "viscous 1": (
        "joint viscous friction 1 N m s/rad the model lacks",
        {"joints": {"damping": 1.0}},
    ),
    "viscous 10": (
        "joint viscous friction 10 N m s/rad the model lacks",
        {"joints": {"damping": 10.0}},
    ),
    "from 1 cm": (
        "an approach from 1 cm above the table (2.5 s, RMS after 1.5 s)",
        {"faults": {"start_offset": 0.01}, "duration": 2.5, "settle": 1.5},
    ),
    "from 5 cm": (
        "an approach from 5 cm above the table (3 s, RMS after 2 s)",
        {"faults": {"start_offset": 0.05}, "duration": 3.0, "settle": 2.0},
    ),
    "mujoco": ("the MuJoCo plant", {"simulation": {"plant": "mujoco"}}),
    "ur5": ("the ur5, 10 N on a table 35 cm up, the same circle", _UR5),
}


# ----------------------------------------------------------------------------- scenarios
def merged(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``changes`` put in, section by section (a None value removes a key)."""
    out = copy.deepcopy(dict(base))
    for name, value in changes.items():
        if isinstance(value, Mapping) and isinstance(out.get(name), dict):
            section = out[name]
            for key, item in value.items():
                if item is None:
                    section.pop(key, None)
                else:
                    section[key] = copy.deepcopy(item)
        else:
            out[name] = copy.deepcopy(value)
    return out


def cell_scenario(cell: str, base: Mapping[str, Any] = BASE) -> dict[str, Any]:
    """The scenario (as a TOML file's dict) of one cell.

    Raises:
        KeyError: for a cell that is not on the board.
    """
    data = merged(base, CELLS[cell][1])
    data["name"] = f"board {cell}"
    return data


def sine_scenario(frequency: float, base: Mapping[str, Any] = BASE) -> dict[str, Any]:
    """The base cell with ``Fd = 10 + 1 sin(2 pi f t)`` N, long enough for the measurement."""
    run = LEAD_IN + max(PERIODS / frequency, 0.5)
    force = {"amplitude": SINE_AMPLITUDE, "omega": 2.0 * math.pi * frequency}
    data = merged(base, {"force": force, "duration": run, "settle": LEAD_IN})
    data["name"] = f"board sine {frequency:g} Hz"
    return data


# --------------------------------------------------------------------------------- gains
def read_gains(path: Path = GAINS_FILE) -> dict[str, dict[str, Any]]:
    """The frozen gains per controller (``{}`` for a controller the file does not list)."""
    data = json.loads(Path(path).read_text())
    return {name: dict(entry["gains"]) for name, entry in data["controllers"].items()}


def hybrid_overrides(gains: Mapping[str, Any]) -> dict[str, Any]:
    """The paper's controller's gains as ``[controller]`` keys.

    Its gains are ``lambda``, ``kd_inertia`` and ``force_integral``.
    """
    return {"controller": dict(gains)} if gains else {}


def _cartesian_kwargs(gains: Mapping[str, Any]) -> dict[str, Any]:
    """A textbook baseline's constructor keywords: ``omega`` and ``zeta`` as its gains."""
    from hybridnn.control.cartesian import CartesianGains

    kw = {k: v for k, v in gains.items() if k not in ("omega", "zeta")}
    if "omega" in gains or "zeta" in gains:
        kw["gains"] = CartesianGains(gains.get("omega", 20.0), gains.get("zeta", 1.0))
    return kw


def _build_tuned(name: str, gains: Mapping[str, Any], ctx: Any) -> Any:
    """``board-tuned``: controller ``name`` with its frozen ``gains`` on ``ctx``."""
    from hybridnn.control.anchors.admittance import AdmittanceController
    from hybridnn.control.anchors.franka_force import FrankaForceController
    from hybridnn.control.anchors.fzi_compliance import CartesianComplianceController
    from hybridnn.control.anchors.fzi_force import CartesianForceController
    from hybridnn.control.anchors.osc import OperationalSpaceController
    from hybridnn.control.impedance import ImpedanceController
    from hybridnn.control.raibert_craig import RaibertCraigController
    from hybridnn.scenarios.baselines import task_controller

    classes: dict[str, Any] = {
        "raibert-craig": RaibertCraigController,
        "impedance": ImpedanceController,
        "admittance": AdmittanceController,
        "fzi-force": CartesianForceController,
        "fzi-compliance": CartesianComplianceController,
        "franka-force": FrankaForceController,
        "osc": OperationalSpaceController,
    }
    cartesian = name in ("raibert-craig", "impedance")
    kw = _cartesian_kwargs(gains) if cartesian else dict(gains)
    return task_controller(classes[name], ctx, **kw)


def use_gains(controller: str, gains: Mapping[str, Any]) -> None:
    """``board-tuned`` builds ``controller`` with ``gains``, in this process, until the next call.

    The builder carries them (no state of this module: a Dask or Ray worker unpickles a
    copy of it per task).
    """
    from hybridnn.scenarios.registry import CONTROLLERS as REGISTRY

    builder = functools.partial(_build_tuned, controller, dict(gains))
    REGISTRY.register(TUNED, builder, replace=True)


# ----------------------------------------------------------------------------------- runs
def run_once(controller: str, data: Mapping[str, Any], gains: Mapping[str, Any]) -> Any:
    """One controller's trajectory on one scenario (a TOML file's dict) with its gains."""
    import logging

    from hybridnn.scenarios.schema import parse_scenario
    from hybridnn.studies.compare import run_controller

    logging.getLogger("hybridnn").setLevel(logging.ERROR)
    if controller == "hybridnn":
        scenario = parse_scenario(merged(data, hybrid_overrides(gains)), str(data["name"]))
        return run_controller(scenario, "hybridnn")
    use_gains(controller, gains)
    return run_controller(parse_scenario(data, str(data["name"])), TUNED)


def cell_row(traj: Any) -> dict[str, Any]:
    """A run's columns: status, force RMS after it settles, peak / Fd, settle time, ...

    ... position RMS and effort used; a stopped run has no RMS (its window was not run
    through).
    """
    from hybridnn.simulation.metrics import compute_metrics
    from hybridnn.studies.compare import stopped_at

    m = compute_metrics(traj)
    stop = stopped_at(traj)
    ran = stop is None
    return {
        "status": m["status"],
        "reason": m["reason"],
        "stopped_at": stop,
        "duration": float(traj.meta["scenario"]["duration"]),
        "force_rms": m["force_error_rms"] if ran else None,
        "peak_ratio": m["force_peak_ratio"],
        "settle_time": m["settle_time"],
        "position_rms": m["position_error_rms"] if ran else None,
        "effort_used": m["effort_used"],
    }


def sine_gain(t: np.ndarray, y: np.ndarray, frequency: float, start: float) -> complex:
    """The complex amplitude of ``y`` at ``frequency`` [Hz] over ``t >= start``.

    A least-squares fit of ``a sin + b cos + c + d t`` (a drift left by the start does
    not leak into the amplitude); returns ``a + i b`` (``abs``: the amplitude).
    """
    keep = t >= start - 1e-12
    tt, yy = t[keep], y[keep]
    w = 2.0 * math.pi * frequency
    A = np.column_stack([np.sin(w * tt), np.cos(w * tt), np.ones_like(tt), tt - tt[0]])
    coef = np.linalg.lstsq(A, yy, rcond=None)[0]
    return complex(coef[0], coef[1])


def sine_row(traj: Any, frequency: float) -> dict[str, Any]:
    """A sine run's gain ``|F| / |Fd|`` at its frequency (None: the run stopped)."""
    from hybridnn.studies.compare import stopped_at

    row = cell_row(traj)
    if stopped_at(traj) is not None:
        return {**row, "gain": None}
    t = np.asarray(traj.t)
    start = float(t[-1]) - PERIODS / frequency
    force = sine_gain(t, np.asarray(traj.force)[:, 0], frequency, start)
    desired = sine_gain(t, np.asarray(traj.force_desired)[:, 0], frequency, start)
    return {**row, "gain": abs(force) / abs(desired)}


def run_job(job: Mapping[str, Any]) -> dict[str, Any]:
    """One board run (a cell or a sine), in whatever process runs it: its row."""
    wall, cpu = time.perf_counter(), time.process_time()
    out = {k: job[k] for k in ("controller", "cell", "frequency")}
    try:
        traj = run_once(job["controller"], job["scenario"], job["gains"])
        f = job["frequency"]
        out.update(cell_row(traj) if f is None else sine_row(traj, f))
    except Exception as exc:  # noqa: BLE001 - a refused cell is a result of the board
        out.update(status="refused", reason=f"{type(exc).__name__}: {exc}"[:300])
    out["wall"] = time.perf_counter() - wall
    out["cpu"] = time.process_time() - cpu
    return out


def jobs(
    controllers: Sequence[str],
    cells: Sequence[str],
    gains: Mapping[str, Mapping[str, Any]],
    frequencies: Sequence[float] = FREQUENCIES,
) -> list[dict[str, Any]]:
    """Every run of the board: each controller on each cell, then on each sine."""
    out: list[dict[str, Any]] = []
    for c in controllers:
        g = dict(gains.get(c, {}))
        for cell in cells:
            out.append(
                dict(controller=c, cell=cell, frequency=None, gains=g, scenario=cell_scenario(cell))
            )
        for f in frequencies:
            out.append(
                dict(controller=c, cell="sine", frequency=f, gains=g, scenario=sine_scenario(f))
            )
    return out


def run_all(
    work: Sequence[Mapping[str, Any]],
    executor: str = "local",
    workers: int = 2,
    address: str | None = None,
    progress: Callable[[dict[str, Any], int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Run the jobs on the chosen executor; the rows in the jobs' order."""
    from hybridnn.studies.executors import local_pool, make_executor

    if executor == "local":
        with local_pool(workers) as pool:
            return _gather(pool, work, progress)
    if __name__ != "__main__":  # the workers cannot import this script: send it by value
        import cloudpickle

        cloudpickle.register_pickle_by_value(sys.modules[__name__])
    pool = make_executor(executor, address, workers)
    assert pool is not None
    try:
        return _gather(pool, work, progress)
    finally:
        pool.shutdown()


def _gather(
    pool: Executor,
    work: Sequence[Mapping[str, Any]],
    progress: Callable[[dict[str, Any], int, int], None] | None,
) -> list[dict[str, Any]]:
    futures: dict[Future[Any], int] = {pool.submit(run_job, dict(j)): i for i, j in enumerate(work)}
    rows: list[dict[str, Any] | None] = [None] * len(work)
    for done, fut in enumerate(as_completed(futures), 1):
        rows[futures[fut]] = row = fut.result()
        if progress is not None:
            progress(row, done, len(work))
    return [r for r in rows if r is not None]


# ------------------------------------------------------------------------------ bandwidth
def bandwidth(frequencies: Sequence[float], gains: Sequence[float | None]) -> dict[str, Any]:
    """The -3 dB force bandwidth [Hz]: up to where ``|F| / |Fd|`` stays within 3 dB of 1.

    From the gains at rising frequencies, the first one out of the band (at or below
    -3 dB, at or above +3 dB: a resonance follows no better than a lag; or a run that
    stopped, gain None) and the one before bracket the edge. Below the band, the corner of
    the first-order response through each point (``f / sqrt(1 / G^2 - 1)``, exact for a
    first-order lag) is interpolated in log frequency by where -3 dB falls between their
    gains in dB; where the point before is at or above 0 dB, and above the band, the dB
    values are interpolated in log frequency instead.

    Returns:
        ``{"hz": value, "bound": "=" | "<" | ">", "note": str}``: ``"<"`` out of the band at
        the lowest frequency, ``">"`` within it at the highest; the note names a stopped run
        or a resonance.
    """
    f = [float(x) for x in frequencies]
    for i, g in enumerate(gains):
        if g is not None and MINUS_3DB < g < 1.0 / MINUS_3DB:
            continue
        note = _why(f[i], g)
        if i == 0:
            return {"hz": f[0], "bound": "<", "note": note}
        lo = gains[i - 1]
        assert lo is not None
        if g is None:  # nothing to interpolate with: the last frequency it followed
            return {"hz": f[i - 1], "bound": "=", "note": note}
        return {"hz": _crossing(f[i - 1], lo, f[i], float(g)), "bound": "=", "note": note}
    return {"hz": f[-1], "bound": ">", "note": ""}


def _why(frequency: float, gain: float | None) -> str:
    """What put a frequency out of the band."""
    if gain is None:
        return f"the run at {frequency:g} Hz stopped"
    if gain >= 1.0:
        return f"{20.0 * math.log10(gain):+.1f} dB at {frequency:g} Hz"
    return ""


def _crossing(f0: float, g0: float, f1: float, g1: float) -> float:
    """Where the band's edge falls between ``(f0, g0)`` (in it) and ``(f1, g1)`` (out of it)."""
    up = g1 >= 1.0
    d0, d1 = 20.0 * math.log10(g0), 20.0 * math.log10(max(g1, 1e-12))
    target = 3.0 if up else -3.0
    w = (d0 - target) / (d0 - d1) if d0 != d1 else 1.0
    if up or g0 >= 1.0 or g1 <= 0.0:
        return math.exp((1.0 - w) * math.log(f0) + w * math.log(f1))
    c0 = f0 / math.sqrt(1.0 / g0**2 - 1.0)
    c1 = f1 / math.sqrt(1.0 / g1**2 - 1.0)
    return math.exp((1.0 - w) * math.log(c0) + w * math.log(c1))


# ------------------------------------------------------------------------------- outputs
def summarize(rows: Iterable[Mapping[str, Any]], frequencies: Sequence[float]) -> dict[str, Any]:
    """The board as one object: cells per controller, the bandwidth per controller."""
    table: dict[str, dict[str, Any]] = {}
    sines: dict[str, dict[float, float | None]] = {}
    for r in rows:
        c = str(r["controller"])
        if r["frequency"] is None:
            table.setdefault(c, {})[str(r["cell"])] = dict(r)
        else:
            gain = r.get("gain") if r.get("status") != "refused" else None
            sines.setdefault(c, {})[float(r["frequency"])] = gain
    bands = {}
    for c, by_f in sines.items():
        fs = [f for f in frequencies if f in by_f]
        bands[c] = {
            **bandwidth(fs, [by_f[f] for f in fs]),
            "gains": {f"{f:g}": by_f[f] for f in fs},
        }
    return {"cells": table, "bandwidth": bands}


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def band_text(band: Mapping[str, Any] | None) -> str:
    """``12.3``, ``< 1`` or ``> 30`` [Hz]."""
    if not band:
        return "-"
    bound = band["bound"]
    return f"{bound} {band['hz']:g}" if bound != "=" else f"{band['hz']:.3g}"


def markdown(board: Mapping[str, Any], controllers: Sequence[str], cells: Sequence[str]) -> str:
    """One table per controller: a row per cell, the board's columns."""
    lines: list[str] = []
    for c in controllers:
        band = board["bandwidth"].get(c)
        lines += [
            f"**{c}** (-3 dB force bandwidth {band_text(band)} Hz)",
            "",
            "| cell | status | force RMS [N] | peak / Fd | settled (1 %) at [s] | "
            "position RMS [mm] | effort used |",
            "|---|---|---|---|---|---|---|",
        ]
        for cell in cells:
            r = board["cells"].get(c, {}).get(cell)
            if r is None:
                continue
            pos = None if r.get("position_rms") is None else 1e3 * r["position_rms"]
            settle = r.get("settle_time")
            lines.append(
                f"| {cell} | {r['status']} | {_fmt(r.get('force_rms'), '.2g')} | "
                f"{_fmt(r.get('peak_ratio'), '.3f')} | "
                f"{'never' if settle is None else format(settle, '.2f')} | "
                f"{_fmt(pos, '.3g')} | {_fmt(r.get('effort_used'), '.2f')} |"
            )
        lines.append("")
    return "\n".join(lines)


def summary_markdown(
    board: Mapping[str, Any], controllers: Sequence[str], cells: Sequence[str]
) -> str:
    """The whole board in one table: the force RMS per cell, ``F`` failed, ``off`` off target."""
    head = "| controller | " + " | ".join(cells) + " | bandwidth [Hz] |"
    lines = [head, "|---|" + "---|" * (len(cells) + 1)]
    for c in controllers:
        items = []
        for cell in cells:
            r = board["cells"].get(c, {}).get(cell)
            items.append(_short(r))
        lines.append(
            f"| {c} | " + " | ".join(items) + f" | {band_text(board['bandwidth'].get(c))} |"
        )
    return "\n".join(lines) + "\n"


#: What stopped a run, by the words of its reason: its short name.
STOPS = (
    ("beyond its bound", "force"),
    ("effort limit", "effort"),
    ("aborts", "1 cm abort"),
    ("inside", "collision"),
    ("where no contact is modelled", "tool contact"),
    ("range", "joint range"),
)


def stop_reason(r: Mapping[str, Any]) -> str:
    """Why a run stopped, in a word or two: its peak / Fd for the force bound."""
    reason = str(r.get("reason", ""))
    for words, name in STOPS:
        if words in reason:
            return f"{_fmt(r.get('peak_ratio'), '.2f')} Fd" if name == "force" else name
    return "stopped"


def rms_text(rms: float | None) -> str:
    """A force RMS [N] in two figures from 1 N up, one below (``10``, ``1.2``, ``0.03``)."""
    if rms is None:
        return "-"
    return f"{rms:.2g}" if rms >= 1.0 else f"{rms:.1g}"


def _short(r: Mapping[str, Any] | None) -> str:
    """A cell of the summary: its force RMS, or what stopped it."""
    if r is None:
        return "-"
    status = r["status"]
    if status == "refused":
        return "refused"
    if status == "failed":
        return f"failed ({stop_reason(r)})"
    value = rms_text(r.get("force_rms"))
    return value if status == "ok" else f"off {value}"


def plot(
    board: Mapping[str, Any], controllers: Sequence[str], cells: Sequence[str], path: Path
) -> Path:
    """The heat map: force RMS / Fd per controller and cell (log colour), the status written in."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    values = np.full((len(controllers), len(cells)), np.nan)
    labels = [["" for _ in cells] for _ in controllers]
    for i, c in enumerate(controllers):
        for j, cell in enumerate(cells):
            r = board["cells"].get(c, {}).get(cell)
            if r is None:
                continue
            labels[i][j], values[i][j] = _tile(r)
    fig, ax = plt.subplots(figsize=(1.0 * len(cells) + 3.4, 0.62 * len(controllers) + 2.2))
    cmap = plt.get_cmap("viridis_r").copy()
    cmap.set_bad("#b8b8b8")
    im = ax.imshow(values, cmap=cmap, vmin=-6, vmax=0, aspect="auto")
    stopped = np.zeros_like(values)
    for i, row in enumerate(labels):
        for j, text in enumerate(row):
            if text.startswith(("failed", "refused")):
                stopped[i, j] = 1.0
    ax.imshow(np.where(stopped > 0, 1.0, np.nan), cmap=ListedColormap(["#7a0019"]), aspect="auto")
    for i, row in enumerate(labels):
        for j, text in enumerate(row):
            dark = stopped[i, j] > 0 or (np.isfinite(values[i, j]) and values[i, j] > -2.5)
            ax.text(
                j,
                i,
                text,
                ha="center",
                va="center",
                fontsize=7.5,
                color="white" if dark else "black",
            )
    bands = [band_text(board["bandwidth"].get(c)) for c in controllers]
    ax.set_yticks(
        range(len(controllers)), [f"{c}  ({b} Hz)" for c, b in zip(controllers, bands, strict=True)]
    )
    ax.set_xticks(range(len(cells)), cells, rotation=40, ha="right")
    ax.set_xticks(np.arange(-0.5, len(cells)), minor=True)
    ax.set_yticks(np.arange(-0.5, len(controllers)), minor=True)
    ax.grid(which="minor", color="white", linewidth=1.5)
    ax.tick_params(which="minor", length=0)
    bar = fig.colorbar(im, ax=ax, fraction=0.025, pad=0.01)
    bar.set_label("log10(force RMS / Fd) after it settles")
    ax.set_title(
        "The board: force RMS [N] after it settles (dark red: stopped, by the force bound at "
        "its peak / Fd, an effort limit, franka's 1 cm abort; 'off': off target); the -3 dB "
        "force bandwidth beside each name",
        fontsize=10,
    )
    from hybridnn.reports.plots import save_figure

    return save_figure(fig, path)


def _tile(r: Mapping[str, Any]) -> tuple[str, float]:
    """A heat-map tile: its text and its colour value (NaN: none)."""
    status = r["status"]
    if status == "refused":
        return "refused", math.nan
    if status == "failed":
        return f"failed\n{stop_reason(r)}", math.nan
    rms = r.get("force_rms")
    if rms is None:
        return status, math.nan
    value = math.log10(max(rms / FORCE, 1e-12))
    text = rms_text(rms)
    return (text if status == "ok" else f"off\n{text}"), value


def report(
    board: Mapping[str, Any], controllers: Sequence[str], cells: Sequence[str], figure: Path
) -> None:
    """The figure, then the tables on stdout."""
    plot(board, controllers, cells, figure)
    print(summary_markdown(board, controllers, cells))
    print(markdown(board, controllers, cells))


# ----------------------------------------------------------------------------------- main
def main(argv: Sequence[str] | None = None) -> int:
    """Run the board; write board.json and the figure; print the tables and the run time."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--executor", choices=("local", "dask", "ray"), default="local")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--address", default=None, help="a Dask scheduler's or a Ray cluster's")
    p.add_argument("--controllers", default=",".join(CONTROLLERS))
    p.add_argument("--cells", default=",".join(CELLS))
    p.add_argument("--frequencies", default=",".join(f"{f:g}" for f in FREQUENCIES))
    p.add_argument("--gains", default=str(GAINS_FILE))
    p.add_argument("--json", default=str(OUT_JSON))
    p.add_argument("--figure", default=str(OUT_FIGURE))
    p.add_argument(
        "--replot", action="store_true", help="the figure and tables again from --json, no run"
    )
    a = p.parse_args(argv)
    controllers = [c for c in a.controllers.split(",") if c]
    cells = [c for c in a.cells.split(",") if c]
    unknown = sorted(set(cells) - set(CELLS)) + sorted(set(controllers) - set(CONTROLLERS))
    if unknown:
        p.error(f"unknown: {', '.join(unknown)}; cells: {', '.join(CELLS)}")
    frequencies = [float(f) for f in a.frequencies.split(",") if f]
    if a.replot:
        board = json.loads(Path(a.json).read_text())
        report(board, controllers, cells, Path(a.figure))
        return 0
    gains = read_gains(Path(a.gains))
    work = jobs(controllers, cells, gains, frequencies)
    t0 = time.perf_counter()

    def progress(row: dict[str, Any], done: int, total: int) -> None:
        what = row["cell"] if row["frequency"] is None else f"{row['frequency']:g} Hz"
        print(
            f"[{done}/{total}] {row['controller']} {what}: {row['status']} ({row['wall']:.1f} s)",
            file=sys.stderr,
            flush=True,
        )

    rows = run_all(work, a.executor, a.workers, a.address, progress)
    wall = time.perf_counter() - t0
    board = summarize(rows, frequencies)
    board["run"] = {
        "command": "python benchmarks/board.py " + " ".join(argv or sys.argv[1:]),
        "executor": a.executor,
        "workers": a.workers,
        "wall_time": wall,
        "cpu_time": sum(r["cpu"] for r in rows),
        "runs": len(rows),
        "frequencies": frequencies,
        "gains": gains,
    }
    board["rows"] = rows
    Path(a.json).write_text(json.dumps(board, indent=1) + "\n")
    report(board, controllers, cells, Path(a.figure))
    print(
        f"{len(rows)} runs in {wall:.0f} s ({board['run']['cpu_time']:.0f} s of CPU) on "
        f"{a.workers} {a.executor} workers"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
