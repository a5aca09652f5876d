"""One tuning procedure for every controller on the board, its gains then frozen.

Each controller (the paper's with the library's defaults among its candidates) gets the
same budget: its ``CANDIDATES`` (six gain sets of its documented gains, the published
defaults first) on the two ``TUNING`` scenarios, which are none of the board's cells (a
lower, softer table with more force and a smaller, faster circle; a stiffer table with less
force, a line, and an approach from 2 cm). A run scores ``force RMS / Fd + position RMS /
1 cm`` after it settles; a stopped run ``10 + the share of the run it did not make`` (worse
than any run that ended, and the later it stopped the better), a refused one 11; a
candidate scores the sum over the scenarios, and the lowest score wins (within 1 % and
1e-3, the earlier candidate: the defaults first). The winners go to ``benchmarks/board_gains.json``
with every candidate's scores and every run, and ``benchmarks/board.py`` reads them back.

``python benchmarks/tune_board.py [--executor local|dask|ray] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import board  # noqa: E402 - the board's runs, beside this script

#: The tuning scenarios: name -> (what they are, the changes to the board's base cell).
TUNING: dict[str, tuple[str, dict[str, Any]]] = {
    "lower softer table": (
        "the table 5 cm lower, 3e3 N/m, 15 N, a 3 cm circle in 2 s (9.4 cm/s)",
        {
            "surface": {"point": [0.0, 0.0, 0.40], "center": [0.3, 0.0, 0.40], "stiffness": 3e3},
            "force": {"desired": 15.0},
            "motion": {"radius": 0.03, "period": 2.0},
        },
    ),
    "stiffer table, line, approach": (
        "3e4 N/m, 6 N, a line along y at 5 cm/s, from 2 cm above (2.5 s, RMS after 1.5 s)",
        {
            "surface": {"stiffness": 3e4},
            "force": {"desired": 6.0},
            "motion": {
                "type": "line",
                "direction": [0.0, 1.0, 0.0],
                "speed": 0.05,
                "radius": None,
                "period": None,
            },
            "faults": {"start_offset": 0.02},
            "duration": 2.5,
            "settle": 1.5,
        },
    ),
}

_ADM_MASS = [5.5, 6.6, 7.7, 8.8, 9.9, 10.1]
_ADM_K = [214.1, 214.2, 214.3, 214.4, 214.5, 214.6]


def _scaled(values: Sequence[float], factor: float) -> list[float]:
    return [round(factor * v, 6) for v in values]


def _p(translation: float) -> list[float]:
    """FZI gains: ``translation`` on the three translations, the source's 1.5 on rotations."""
    return [translation] * 3 + [1.5] * 3


#: Per controller, six gain sets of its documented gains, the published defaults first.
CANDIDATES: dict[str, list[dict[str, Any]]] = {
    "hybridnn": [  # the rate k of Kd = k M(q0) and lambda = k, and k_i as a share of lambda
        {"lambda": 100.0, "kd_inertia": 100.0, "force_integral": 25.0},
        {"lambda": 100.0, "kd_inertia": 100.0, "force_integral": 50.0},
        {"lambda": 70.0, "kd_inertia": 70.0, "force_integral": 17.5},
        {"lambda": 70.0, "kd_inertia": 70.0, "force_integral": 35.0},
        {"lambda": 50.0, "kd_inertia": 50.0, "force_integral": 12.5},
        {"lambda": 50.0, "kd_inertia": 50.0, "force_integral": 25.0},
    ],
    "raibert-craig": [  # omega [rad/s], zeta, kf, ki [1/s] (docs/comparison.md's search)
        {"omega": 20.0, "zeta": 1.0, "kf": 1.0, "ki": 30.0},
        {"omega": 20.0, "zeta": 1.0, "kf": 3.0, "ki": 30.0},
        {"omega": 20.0, "zeta": 1.0, "kf": 1.0, "ki": 100.0},
        {"omega": 30.0, "zeta": 1.0, "kf": 1.0, "ki": 30.0},
        {"omega": 30.0, "zeta": 1.0, "kf": 3.0, "ki": 100.0},
        {"omega": 20.0, "zeta": 2.0, "kf": 0.2, "ki": 5.0},
    ],
    "impedance": [  # omega [rad/s], zeta, normal_stiffness [N/m]
        {"omega": 20.0, "zeta": 1.0, "normal_stiffness": 1e4},
        {"omega": 20.0, "zeta": 1.0, "normal_stiffness": 3e3},
        {"omega": 30.0, "zeta": 1.0, "normal_stiffness": 1e4},
        {"omega": 20.0, "zeta": 2.0, "normal_stiffness": 1e4},
        {"omega": 30.0, "zeta": 2.0, "normal_stiffness": 3e3},
        {"omega": 20.0, "zeta": 2.0, "normal_stiffness": 3e4},
    ],
    "admittance": [  # mass [kg], stiffness [N/m] per axis, damping_ratio
        {"mass": _ADM_MASS, "stiffness": _ADM_K, "damping_ratio": [2.828427] * 6},
        {"mass": _scaled(_ADM_MASS, 0.3), "stiffness": _ADM_K, "damping_ratio": [2.828427] * 6},
        {"mass": _ADM_MASS, "stiffness": _scaled(_ADM_K, 0.1), "damping_ratio": [2.828427] * 6},
        {
            "mass": _scaled(_ADM_MASS, 0.3),
            "stiffness": _scaled(_ADM_K, 0.1),
            "damping_ratio": [2.828427] * 6,
        },
        {"mass": _ADM_MASS, "stiffness": _ADM_K, "damping_ratio": [1.0] * 6},
        {"mass": _scaled(_ADM_MASS, 3.0), "stiffness": _ADM_K, "damping_ratio": [2.828427] * 6},
    ],
    "fzi-force": [  # p_gains, d_gains (translations; rotations the source's)
        {"p_gains": _p(0.05), "d_gains": [0.0] * 6},
        {"p_gains": _p(0.02), "d_gains": [0.0] * 6},
        {"p_gains": _p(0.1), "d_gains": [0.0] * 6},
        {"p_gains": _p(0.2), "d_gains": [0.0] * 6},
        {"p_gains": _p(0.05), "d_gains": [0.005] * 3 + [0.0] * 3},
        {"p_gains": _p(0.1), "d_gains": [0.005] * 3 + [0.0] * 3},
    ],
    "fzi-compliance": [  # stiffness [N/m, N m/rad], p_gains, d_gains
        {"stiffness": [500.0] * 3 + [20.0] * 3, "p_gains": _p(0.05)},
        {"stiffness": [1000.0] * 3 + [20.0] * 3, "p_gains": _p(0.05)},
        {"stiffness": [250.0] * 3 + [20.0] * 3, "p_gains": _p(0.05)},
        {"stiffness": [500.0] * 3 + [20.0] * 3, "p_gains": _p(0.1)},
        {"stiffness": [1000.0] * 3 + [20.0] * 3, "p_gains": _p(0.1)},
        {"stiffness": [500.0] * 3 + [20.0] * 3, "p_gains": _p(0.02)},
    ],
    "franka-force": [  # k_p, k_i [1/s], filter_gain (per period)
        {"k_p": 1.0, "k_i": 2.0, "filter_gain": 0.001},
        {"k_p": 0.5, "k_i": 2.0, "filter_gain": 0.001},
        {"k_p": 1.0, "k_i": 5.0, "filter_gain": 0.001},
        {"k_p": 1.0, "k_i": 2.0, "filter_gain": 0.01},
        {"k_p": 0.5, "k_i": 5.0, "filter_gain": 0.01},
        {"k_p": 2.0, "k_i": 2.0, "filter_gain": 0.01},
    ],
    "osc": [  # motion_stiffness [1/s^2], motion_damping_ratio, wrench_stiffness
        {"motion_stiffness": 100.0, "motion_damping_ratio": 1.0, "wrench_stiffness": 0.1},
        {"motion_stiffness": 400.0, "motion_damping_ratio": 1.0, "wrench_stiffness": 0.1},
        {"motion_stiffness": 100.0, "motion_damping_ratio": 1.0, "wrench_stiffness": 0.5},
        {"motion_stiffness": 100.0, "motion_damping_ratio": 1.0, "wrench_stiffness": 0.02},
        {"motion_stiffness": 400.0, "motion_damping_ratio": 1.0, "wrench_stiffness": 0.5},
        {"motion_stiffness": 400.0, "motion_damping_ratio": 2.0, "wrench_stiffness": 0.1},
    ],
}
#: A stopped or refused run's score.
STOPPED = 10.0
#: Scores closer than this (0.1 % of Fd of force RMS, 10 um of position RMS) are equal:
#: below what the board's tables show, the earlier candidate stays.
RESOLUTION = 1e-3


def tuning_scenario(name: str) -> dict[str, Any]:
    """A tuning scenario (a TOML file's dict): the base cell with its changes."""
    data = board.merged(board.BASE, TUNING[name][1])
    data["name"] = f"tuning {name}"
    return data


def score(row: Mapping[str, Any], force: float) -> float:
    """``force RMS / Fd + position RMS / 1 cm``, or ``STOPPED`` and more for a run that stopped.

    A stopped run: ``STOPPED`` plus the share of its run it did not make; a refused one
    ``STOPPED + 1``.
    """
    if row.get("status") == "refused":
        return STOPPED + 1.0
    if row.get("stopped_at") is not None:
        return STOPPED + 1.0 - float(row["stopped_at"]) / float(row["duration"])
    return float(row["force_rms"]) / force + float(row["position_rms"]) / 0.01


def tuning_jobs(controllers: Sequence[str]) -> list[dict[str, Any]]:
    """Every tuning run: each candidate of each controller on each tuning scenario."""
    out = []
    for c in controllers:
        for k, gains in enumerate(CANDIDATES[c]):
            for name in TUNING:
                out.append(
                    dict(
                        controller=c,
                        cell=name,
                        frequency=None,
                        gains=gains,
                        scenario=tuning_scenario(name),
                        candidate=k,
                    )
                )
    return out


def choose(rows: Sequence[Mapping[str, Any]], controllers: Sequence[str]) -> dict[str, Any]:
    """The winners and every candidate's scores, per controller."""
    out: dict[str, Any] = {}
    for c in controllers:
        cands = []
        for k, gains in enumerate(CANDIDATES[c]):
            mine = [r for r in rows if r["controller"] == c and r["candidate"] == k]
            scores = {
                str(r["cell"]): score(r, float(tuning_scenario(str(r["cell"]))["force"]["desired"]))
                for r in mine
            }
            statuses = {str(r["cell"]): r["status"] for r in mine}
            cands.append(
                {
                    "gains": gains,
                    "scores": scores,
                    "statuses": statuses,
                    "score": sum(scores.values()),
                }
            )
        best = 0
        for k, cand in enumerate(cands):
            if cand["score"] < 0.99 * cands[best]["score"] - RESOLUTION:
                best = k
        out[c] = {
            "gains": cands[best]["gains"],
            "chosen": best,
            "published": cands[0]["gains"],
            "candidates": cands,
        }
    return out


def _print(chosen: Mapping[str, Any]) -> None:
    for c, entry in chosen.items():
        best = entry["candidates"][entry["chosen"]]
        print(
            f"{c}: candidate {entry['chosen']} {entry['gains']} score {best['score']:.3g} "
            f"(defaults {entry['candidates'][0]['score']:.3g})"
        )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the tuning; write the gains file; print the winners."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--executor", choices=("local", "dask", "ray"), default="local")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--address", default=None)
    p.add_argument("--controllers", default=",".join(board.CONTROLLERS))
    p.add_argument("--out", default=str(board.GAINS_FILE))
    p.add_argument(
        "--rescore", action="store_true", help="choose again from the runs in the file, no run"
    )
    a = p.parse_args(argv)
    controllers = [c for c in a.controllers.split(",") if c]
    if a.rescore:
        data = json.loads(Path(a.out).read_text())
        data["controllers"] = choose(data["runs"], controllers)
        Path(a.out).write_text(json.dumps(data, indent=1) + "\n")
        _print(data["controllers"])
        return 0
    work = tuning_jobs(controllers)
    t0 = time.perf_counter()

    def progress(row: dict[str, Any], done: int, total: int) -> None:
        print(
            f"[{done}/{total}] {row['controller']} {row['cell']}: {row['status']} "
            f"({row['wall']:.1f} s)",
            file=sys.stderr,
            flush=True,
        )

    rows = board.run_all(work, a.executor, a.workers, a.address, progress)
    for r, j in zip(rows, work, strict=True):
        r["candidate"] = j["candidate"]
    chosen = choose(rows, controllers)
    wall = time.perf_counter() - t0
    data = {
        "procedure": {
            "text": __doc__.split("\n\n")[1].replace("\n", " "),
            "scenarios": {name: what for name, (what, _) in TUNING.items()},
            "budget": {c: len(CANDIDATES[c]) * len(TUNING) for c in controllers},
            "command": "python benchmarks/tune_board.py " + " ".join(argv or sys.argv[1:]),
            "wall_time": wall,
            "cpu_time": sum(r["cpu"] for r in rows),
        },
        "controllers": chosen,
        "runs": [{k: v for k, v in r.items() if k != "scenario"} for r in rows],
    }
    Path(a.out).write_text(json.dumps(data, indent=1) + "\n")
    _print(chosen)
    print(f"{len(rows)} runs in {wall:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
