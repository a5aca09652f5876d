"""The compiled core against the Python path, in one run: the plant step and the closed loop.

For the benchmark arms of ``benchmarks/run.py`` (the two-link arm, ur5, panda, a 30-link
chain): the built-in plant's RK4 step with the compiled core and without it, beside its
floor (the Pinocchio calls it makes, timed from Python); the sampled 1 kHz closed loop's
real-time factor (nominal-nn) both ways; two threads stepping two plants through the
core, against one (the GIL is released in the core's call, so two threads on two cores
should step close to twice as many); and the tail of 100,000 panda plant steps: the Python
path, the core called from a Python loop, the core's own C++ loop. Needs the core
(``hybridnn compile --core``).
Run: ``python benchmarks/core.py`` (writes ``benchmarks/core.json``, prints the table).
"""

from __future__ import annotations

import importlib.util
import json
import os
import threading
import time
from pathlib import Path

import numpy as np

from hybridnn import PinocchioPlant, core
from hybridnn.control.timing import step_summary

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("bench_run", HERE / "run.py")
assert _spec is not None and _spec.loader is not None
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def _with_core(on: bool) -> None:
    os.environ["HYBRIDNN_CORE"] = "1" if on else "0"


def threads(robot, surface, q, count: int, seconds: float = 1.0) -> float:  # type: ignore[no-untyped-def]
    """Plant steps per second with ``count`` threads, each its own plant, through the core."""
    plants = [PinocchioPlant(robot.copy(), surface) for _ in range(count)]
    done = threading.Event()
    counts = [0] * count
    v, tau = np.zeros(robot.nv), np.zeros(robot.nv)

    def work(i: int) -> None:
        plant = plants[i]
        while not done.is_set():
            plant.step(q, v, tau, 0.0, 1e-3)
            counts[i] += 1

    workers = [threading.Thread(target=work, args=(i,)) for i in range(count)]
    for w in workers:
        w.start()
    time.sleep(seconds)  # a measurement window, not a wait for a condition
    done.set()
    for w in workers:
        w.join()
    return sum(counts) / seconds


def main() -> None:
    if core.load() is None:
        raise SystemExit("the core is not built: hybridnn compile --core")
    rows = {}
    for name, (robot, surface, q) in bench.arms().items():
        v = np.random.default_rng(0).uniform(-0.5, 0.5, robot.nv)
        tau = np.zeros(robot.nv)
        floor = bench.timeit(bench.plant_floor_call(robot, q, v))["median_us"]
        row: dict[str, float] = {"floor_us": floor}
        for on in (False, True):
            _with_core(on)
            plant = PinocchioPlant(robot, surface)
            key = "core" if on else "python"
            step = bench.timeit(lambda p=plant, q=q, v=v, tau=tau: p.step(q, v, tau, 0.0, 1e-3))
            row[f"step_{key}_us"] = step["median_us"]
            row[f"rtf_sampled_{key}"] = bench.rtf(robot, surface, q, "sampled", 2.0)
        _with_core(True)
        one, two = threads(robot, surface, q, 1), threads(robot, surface, q, 2)
        row.update(threads_1_per_s=one, threads_2_per_s=two)
        rows[name] = row
        print(name, {k: round(x, 2) for k, x in row.items()}, flush=True)
    rows["tail"] = tail()
    (HERE / "core.json").write_text(json.dumps(rows, indent=1) + "\n")
    print(table(rows))
    print(tail_table(rows["tail"]))


def tail(steps: int = 100_000) -> dict[str, dict[str, float]]:
    """The panda's plant step timed ``steps`` times, three ways.

    The Python path, the core from a Python loop, the core's own C++ loop (no Python, no GIL).
    """
    robot, surface, q = bench.arms()["panda"]
    v, tau = np.zeros(robot.nv), np.zeros(robot.nv)
    out = {}
    for name, on in (("python", False), ("core, Python loop", True)):
        _with_core(on)
        plant = PinocchioPlant(robot, surface)
        times = np.empty(steps)
        for k in range(steps):
            t0 = time.perf_counter_ns()
            plant.step(q, v, tau, 0.0, 1e-3)
            times[k] = 1e-3 * (time.perf_counter_ns() - t0)
        out[name] = step_summary(times)
    plant = PinocchioPlant(robot, surface)
    compiled = plant.compiled()
    assert compiled is not None
    out["core, C++ loop"] = step_summary(compiled.run(q, v, tau, 1e-3, steps)[2])
    return out


def tail_table(rows: dict[str, dict[str, float]]) -> str:
    """The tail's markdown table."""
    out = [
        "| panda plant step, 100,000 | p50 [us] | p99 [us] | p99.9 [us] | max [us] | > 300 us |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        out.append(
            f"| {name} | {r['p50_us']:.1f} | {r['p99_us']:.1f} | {r['p999_us']:.1f} "
            f"| {r['max_us']:.0f} | {r['over_300_us']} |"
        )
    return "\n".join(out)


def table(rows: dict[str, dict[str, float]]) -> str:
    """The markdown table of a run."""
    out = [
        "| arm | plant RK4 step, Python [us] | compiled core [us] | floor [us] | speed-up "
        "| RTF 1 kHz sampled, Python | with the core | 2 threads / 1 (core) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        if name == "tail":
            continue
        out.append(
            f"| {name} | {r['step_python_us']:.1f} | {r['step_core_us']:.1f} | {r['floor_us']:.1f} "
            f"| {r['step_python_us'] / r['step_core_us']:.2f}x | {r['rtf_sampled_python']:.1f}x "
            f"| {r['rtf_sampled_core']:.1f}x | {r['threads_2_per_s'] / r['threads_1_per_s']:.2f}x |"
        )
    return "\n".join(out)


if __name__ == "__main__":
    main()
