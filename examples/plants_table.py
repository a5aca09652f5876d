"""The built-in plant beside MuJoCo: frictionless and with Coulomb friction mu = 0.3.

The paper's wall (its task, no gain given: ``paper_wall_defaults.toml``) and the panda on
its table (``panda_table_circle.toml``), with the known model, the network on a nominal
model (the paper's incorrect model; the panda's masses 30 % low) and the network alone,
sampled at 1 kHz; with friction, once with the paper's normal-only law and once with a
6-axis sensor whose friction drag the controller feeds forward. Writes
``out/plants/table.md``.

Run: ``python examples/plants_table.py [--jobs 2]``.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from hybridnn.files import atomic_write_text
from hybridnn.scenarios.build import load_scenario, run_scenario
from hybridnn.simulation.metrics import compute_metrics

HERE = Path(__file__).resolve().parent
CASES = {
    "paper_wall_defaults": {
        "known": ["controller.compensator='known'"],
        "nominal + nn": [
            "controller.compensator='nominal-nn'",
            "controller.nominal_urdf='two_link_planar_incorrect'",
        ],
        "nn": ["controller.compensator='nn'"],
    },
    "panda_table_circle": {
        "known": ["controller.compensator='known'"],
        "nominal + nn": ["controller.compensator='nominal-nn'", "controller.mass_scale=0.7"],
        "nn": ["controller.compensator='nn'"],
    },
}
CONTACTS = {
    "frictionless": [],
    "mu 0.3, normal force": ["surface.friction=0.3"],
    "mu 0.3, 6-axis sensor": ["surface.friction=0.3", "faults.wrench_sensor=true"],
}
PLANTS = ("pinocchio", "mujoco")


def _cell(args: tuple[str, str, str]) -> str:
    case, comp, contact = args
    cells = []
    for plant in PLANTS:
        sets = [*CASES[case][comp], *CONTACTS[contact], f"simulation.plant='{plant}'"]
        m = compute_metrics(run_scenario(load_scenario(HERE / f"{case}.toml", sets)))
        mark = "" if m["status"] == "ok" else f" ({m['status']})"
        cells.append(f"{m['force_error_rms']:.2g}{mark} | {1e3 * m['position_error_rms']:.2g}")
    return f"| {case} | {comp} | {contact} | {' | '.join(cells)} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--out", default="out/plants", help="output folder")
    args = parser.parse_args()
    rows = [(case, comp, c) for case in CASES for comp in CASES[case] for c in CONTACTS]
    lines = [
        "| scenario | compensator | contact | force RMS [N], built-in | pos RMS [mm], built-in "
        "| force RMS [N], MuJoCo | pos RMS [mm], MuJoCo |",
        "|---|---|---|---|---|---|---|",
    ]
    with ProcessPoolExecutor(args.jobs) as pool:
        for line in pool.map(_cell, rows):
            print(line, flush=True)
            lines.append(line)
    atomic_write_text(Path(args.out) / "table.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
