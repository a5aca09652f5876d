"""The combination matrix: every surface x sensor x plant x arm x path, with the defaults.

Runs every cell of ``hybridnn.studies.combinations`` (180: five surfaces, three sensors,
two plants, three arms, hold and a path; 1 kHz sampled, the library's defaults), each in a
worker process, and writes the table (one row per cell: status or refusal, force RMS / Fd
and peak / Fd of the plant's own force, the least link clearance, the peak effort, the
loop) into ``docs/combinations.md`` between its markers, with the command and its run
time, and every row into ``out/combinations/rows.json``. Exits 1 if a cell said ok and
missed a mark, or neither met the marks nor was refused by name.

Run: ``python examples/combination_matrix.py [--jobs 2] [--duration 2] [--only panda plane]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

from hybridnn.files import atomic_write_text
from hybridnn.studies.combinations import DURATION, cells, run_cell, table_markdown
from hybridnn.studies.executors import local_pool

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "combinations.md"
BEGIN, END = "<!-- table: begin -->", "<!-- table: end -->"


def _write_doc(table: str, command: str, wall: float, summary: str) -> None:
    """Put the table, the command and its run time between the page's markers."""
    text = DOC.read_text()
    head, _, rest = text.partition(BEGIN)
    _, _, tail = rest.partition(END)
    body = f"{BEGIN}\n`{command}`: {wall / 60:.1f} min on this machine; {summary}.\n\n{table}{END}"
    atomic_write_text(DOC, head + body + tail)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--duration", type=float, default=DURATION, help="per cell [s]")
    parser.add_argument(
        "--only", nargs="*", default=[], help="only the cells whose label has all these words"
    )
    parser.add_argument("--out", default="out/combinations", help="rows.json's folder")
    parser.add_argument("--no-doc", action="store_true", help="leave docs/combinations.md")
    args = parser.parse_args()
    todo = [c for c in cells() if all(w in c.label.split() for w in args.only)]
    rows = []
    wall = time.perf_counter()
    with local_pool(args.jobs) as pool:
        futures = [pool.submit(run_cell, c, args.duration) for c in todo]
        for i, (cell, future) in enumerate(zip(todo, futures, strict=True), 1):
            row = future.result()
            rows.append(row)
            why = "; ".join(row.get("missed") or []) or row.get("reason") or ""
            what = row["status"] if row["status"] == "ok" else f"{row['status']}: {why}"
            print(f"[{i}/{len(todo)}] {cell.label}: {what}", flush=True)
    wall = time.perf_counter() - wall
    out = Path(args.out)
    atomic_write_text(out / "rows.json", json.dumps(rows, indent=1) + "\n")
    counts = Counter(r["status"] for r in rows)
    summary = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    table = table_markdown(rows)
    print(table)
    print(f"{len(rows)} cells: {summary}; {wall / 60:.1f} min")
    if not args.no_doc and not args.only:
        command = "python examples/combination_matrix.py"
        command += f" --jobs {args.jobs}" + (
            f" --duration {args.duration:g}" if args.duration != DURATION else ""
        )
        _write_doc(table, command, wall, summary)
    bad = sum(r["status"] not in ("ok", "refused") for r in rows)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
