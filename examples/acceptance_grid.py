"""The acceptance grid: every fixed-base arm of example-robot-data, with the defaults.

Each arm (6 or 7 joints, gripper locked) presses on a table, a wall and a tilted plane
while tracing a 3 cm circle, with the known model, with a nominal model 30 % light
plus the network and with the network alone, from rest on the surface and from 1 cm and
5 cm off it, as a 1 kHz digital controller, with no gain given (see
``hybridnn.studies.acceptance``); the shipped planar arms too. Writes
``out/acceptance/table.md`` and ``rows.json`` and exits 1 if a cell fails.

Run: ``python examples/acceptance_grid.py [--jobs 2] [--arms panda ur5] [--duration 4]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from hybridnn.files import atomic_write_text
from hybridnn.studies.acceptance import (
    COMPENSATORS,
    PLANES,
    STARTS,
    fixed_base_arms,
    grid_markdown,
    planar_arms,
    run_cell,
)


def _cell(args: tuple) -> dict:
    return run_cell(*args)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", nargs="*", help="only these arms (default: all)")
    parser.add_argument("--planes", nargs="*", default=list(PLANES), choices=PLANES)
    parser.add_argument("--compensators", nargs="*", default=list(COMPENSATORS))
    parser.add_argument("--starts", nargs="*", default=list(STARTS), choices=list(STARTS))
    parser.add_argument("--duration", type=float, default=4.0, help="per run [s]")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--out", default="out/acceptance", help="output folder")
    args = parser.parse_args()
    arms = fixed_base_arms() + planar_arms()
    if args.arms:
        unknown = set(args.arms) - {a.name for a in arms}
        if unknown:
            parser.error(f"unknown arms {sorted(unknown)}; known: {[a.name for a in arms]}")
        arms = [a for a in arms if a.name in args.arms]
    cells = [
        (a, p, c, args.duration, s)
        for a in arms
        for p in args.planes
        for c in args.compensators
        for s in args.starts
    ]
    rows = []
    with ProcessPoolExecutor(args.jobs) as pool:
        for i, row in enumerate(pool.map(_cell, cells), 1):
            rows.append(row)
            mark = "pass" if row["passed"] else f"FAIL ({row['status']}: {row.get('reason')})"
            print(
                f"[{i}/{len(cells)}] {row['arm']} {row['plane']} {row['compensator']} "
                f"{row['start']}: {mark}",
                flush=True,
            )
    out = Path(args.out)
    table = grid_markdown(rows)
    atomic_write_text(out / "table.md", table)
    atomic_write_text(out / "rows.json", json.dumps(rows, indent=1) + "\n")
    print(table)
    failed = sum(not r["passed"] for r in rows)
    print(f"{len(rows) - failed}/{len(rows)} cells pass; wrote {out}/table.md, rows.json")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
