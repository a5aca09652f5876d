"""A sweep interrupted twice (SIGINT, then SIGTERM) and resumed: every run accounted for.

Runs ``hybridnn sweep`` as a user would, sends SIGINT to its main process after
``--after`` seconds, runs the same command again, sends SIGTERM, runs it once more to the
end, and prints the counts read back from ``runs.jsonl``: runs, unique seeds, failed
runs, and the wall time of each leg.

Run: ``python examples/interrupted_sweep.py [--runs 2000] [--duration 0.05] [--after 20]``.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def leg(command: list[str], signum: int | None, after: float) -> tuple[int, float, str]:
    """Run the command; send ``signum`` after ``after`` s (None: let it finish)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if signum is not None:
        try:
            proc.wait(timeout=after)
        except subprocess.TimeoutExpired:
            proc.send_signal(signum)
    _, err = proc.communicate(timeout=600)
    return proc.returncode, time.perf_counter() - t0, err.strip().splitlines()[-1] if err else ""


def main() -> None:
    """Three legs of one sweep, then the counts."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2000)
    parser.add_argument("--duration", type=float, default=0.05, help="of each run [s]")
    parser.add_argument("--after", type=float, default=20.0, help="interrupt after [s]")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=None, help="sweep folder (default: a temporary one)")
    args = parser.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="hybridnn-sweep-"))
    command = [
        sys.executable, "-m", "hybridnn.cli.main", "sweep", str(HERE / "paper_wall.toml"),
        "--runs", str(args.runs), "--duration", str(args.duration),
        "--workers", str(args.workers), "--perturb", "mass=0.3,stiffness=2,noise=0.1",
        "-q", "--out", str(out),
    ]  # fmt: skip
    print("| leg | exit code | wall [s] | runs in runs.jsonl | last stderr line |")
    print("|---|---|---|---|---|")
    total = 0.0
    for name, signum in (("1 (SIGINT)", signal.SIGINT), ("2 (SIGTERM)", signal.SIGTERM),
                         ("3 (to the end)", None)):  # fmt: skip
        code, wall, last = leg(command, signum, args.after)
        total += wall
        lines = (out / "runs.jsonl").read_text().splitlines()
        print(f"| {name} | {code} | {wall:.1f} | {len(lines)} | {last[:90]} |")
    rows = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]
    seeds = [r["seed"] for r in rows]
    failed = sum(r.get("status") != "ok" for r in rows)
    print()
    print(
        f"runs: {len(rows)}; unique seeds: {len(set(seeds))}; all of 0..{args.runs - 1}: "
        f"{sorted(set(seeds)) == list(range(args.runs))}; failed: {failed}; "
        f"wall time: {total:.1f} s; folder: {out}"
    )


if __name__ == "__main__":
    main()
