"""The shipped examples' workpieces: each solid, the links' least clearance, the check's cost.

Each scenario is built (its path is checked against its workpiece before anything is
simulated: a link inside refuses it); the table gives the solid, the link that comes
nearest along the desired path, where and when, and the time one run-time check takes
at the start posture (its median over 200 calls; a run checks every 10 ms).

    python examples/workpiece_clearance.py                       # every example with an arm
    python examples/workpiece_clearance.py panda_table_circle    # some of them
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from hybridnn.scenarios.build import build_scenario, load_scenario

HERE = Path(__file__).resolve().parent
#: The examples whose arms have collision geometry (the planar arms' URDFs have none).
ARMS = sorted(
    p.stem for p in HERE.glob("*.toml") if not p.stem.startswith(("three_link", "paper", "own"))
)


def row(name: str, calls: int = 200) -> str:
    """One example's line of the table."""
    built = build_scenario(load_scenario(HERE / f"{name}.toml"))
    check = built.limits.workpiece
    assert check is not None and built.workpiece is not None
    found = check.describe()["path_clearance"]
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        check.breach(built.q0, check.every - 1)
        times.append(time.perf_counter() - t0)
    least = f"{100 * found['distance']:.2f} cm, {found['link']}, t = {found['t']:.2f} s"
    return (
        f"| {name} | {built.workpiece.describe()} | {len(check.links)} ({', '.join(check.tool)}) "
        f"| {least} | {1e6 * float(np.median(times)):.0f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("examples", nargs="*", default=ARMS, help="example names (no .toml)")
    args = parser.parse_args()
    print("| example | workpiece | links checked (tool) | least clearance | check [us] |")
    print("|---|---|---|---|---|")
    for name in args.examples:
        print(row(name), flush=True)


if __name__ == "__main__":
    main()
