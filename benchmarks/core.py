"""The compiled core against the Python path, before and after in one run.

For the benchmark arms of ``benchmarks/run.py`` (the two-link arm, ur5, panda, a 30-link
chain), each measured without the core (``HYBRIDNN_CORE=0``, the Python path: "before") and
with it ("after"):

- the controller update (``HybridController.update``, nominal-nn) called from Python, beside
  its floor (the Pinocchio calls it makes, timed from Python); the compiled update timed in
  C++ beside the same Pinocchio calls timed in C++;
- the built-in plant's RK4 step beside its floor;
- the closed loop's real-time factor at 1 kHz, sampled and continuous (``simulate``), beside
  the floors' (the controller's floor once or four times per period, plus the plant's), and
  the compiled loop alone (``run_compiled``);
- two threads each running a compiled loop (or stepping a plant), against one: the core holds
  no GIL, so two threads on two cores should do close to twice as much;
- the tail of 100,000 panda periods: the plant step three ways, the compiled closed loop;
- the paper reproduction (``reproduce``, in-process) wall time.

Needs the core (built at install: ``pip install .``).
Run: ``python benchmarks/core.py`` (writes ``benchmarks/core.json``, prints the tables);
``python benchmarks/core.py --update OUT.json`` measures the update rows alone (the update
from Python, with and without the core, beside its floors), so that two builds of the core
can be compared in turns on a loaded machine.
"""

from __future__ import annotations

import importlib.util
import json
import os
import threading
import time
from pathlib import Path

import numpy as np

from hybridnn import PinocchioPlant, core, run_compiled
from hybridnn.control.interface import Measurement
from hybridnn.control.timing import step_summary

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("bench_run", HERE / "run.py")
assert _spec is not None and _spec.loader is not None
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def _with_core(on: bool) -> None:
    os.environ["HYBRIDNN_CORE"] = "1" if on else "0"


def threads(robot, surface, q, count: int, seconds: float = 1.0, loop: bool = False) -> float:  # type: ignore[no-untyped-def]
    """Plant steps (or compiled-loop periods) per second with ``count`` threads, one plant each."""
    plants = [PinocchioPlant(robot.copy(), surface) for _ in range(count)]
    ctrls = [bench.controller(robot, surface, q, "nominal-nn", _posture(robot)) for _ in plants]
    done = threading.Event()
    counts = [0] * count
    v, tau = np.zeros(robot.nv), np.zeros(robot.nv)

    def work(i: int) -> None:
        plant = plants[i]
        while not done.is_set():
            if loop:  # 0.1 s of the closed loop in one call
                run_compiled(plant, ctrls[i], 0.1, q)
                counts[i] += 100
            else:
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


def _posture(robot) -> float:  # type: ignore[no-untyped-def]
    return 20.0 if robot.nv > 7 else 0.0  # the 30-link chain's null space (run.py's rtf)


def compiled_update(robot, surface, q, v) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """The compiled update timed in C++ (20,000 calls), and the same Pinocchio calls there."""
    ctrl = bench.controller(robot, surface, q, "nominal-nn")
    assert ctrl.core is not None
    ctrl.evaluate(Measurement(0.1, q, v, np.array([5.0]), None))  # the input the core keeps
    return {
        "update_cpp_us": float(np.median(ctrl.core.time(20_000))),
        "floor_cpp_us": float(np.median(ctrl.core.time(20_000, floor=True))),
    }


def per_arm(name: str, robot, surface, q) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """One arm's row: before (Python path) and after (the core)."""
    v = np.random.default_rng(0).uniform(-0.5, 0.5, robot.nv)
    tau, F = np.zeros(robot.nv), np.array([5.0])
    row: dict[str, float] = {
        "plant_floor_us": bench.timeit(bench.plant_floor_call(robot, q, v))["median_us"],
        "update_floor_us": bench.timeit(bench.floor_call(robot, q, v, "nominal-nn"))["median_us"],
    }
    for on in (False, True):
        _with_core(on)
        key = "core" if on else "python"
        plant = PinocchioPlant(robot, surface)
        step = bench.timeit(lambda p=plant, q=q, v=v, tau=tau: p.step(q, v, tau, 0.0, 1e-3))
        row[f"step_{key}_us"] = step["median_us"]
        ctrl = bench.controller(robot, surface, q, "nominal-nn")
        assert (ctrl.core is not None) == on
        row[f"update_{key}_us"] = bench.timeit(
            lambda c=ctrl, q=q, v=v, F=F: c.update(0.1, q, v, F)
        )["median_us"]
        for mode in ("sampled", "continuous"):
            row[f"rtf_{mode}_{key}"] = bench.rtf(robot, surface, q, mode, 2.0)
    row.update(compiled_update(robot, surface, q, v))
    for mode, calls in (("sampled", 1), ("continuous", 4)):
        row[f"floor_rtf_{mode}"] = 1e3 / (calls * row["update_floor_us"] + row["plant_floor_us"])
    plant, ctrl = (
        PinocchioPlant(robot, surface),
        bench.controller(robot, surface, q, "nominal-nn", _posture(robot)),
    )
    run_compiled(plant, ctrl, 0.05, q)  # warm up
    t0 = time.perf_counter()
    run = run_compiled(plant, ctrl, 2.0, q)
    row["rtf_compiled_loop"] = 2.0 / (time.perf_counter() - t0)
    assert run.status == "ok", run.status
    row["threads_1_per_s"], row["threads_2_per_s"] = (
        threads(robot, surface, q, 1),
        threads(robot, surface, q, 2),
    )
    row["loop_threads_1_per_s"], row["loop_threads_2_per_s"] = (
        threads(robot, surface, q, 1, loop=True),
        threads(robot, surface, q, 2, loop=True),
    )
    return row


def reproduction() -> dict[str, float]:
    """``reproduce`` in-process, warm (one run first), before and after."""
    import tempfile

    from hybridnn.studies.reproduce import reproduce

    out = {}
    for on in (False, True):
        _with_core(on)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            reproduce(tmp, progress=False)
            out["core" if on else "python"] = time.perf_counter() - t0
    return out


def cpu_timeit(fn, repeat: int = 9, min_time: float = 0.05) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """``bench.timeit`` on the thread's CPU clock: a call's cost without the time it waits.

    On a machine shared with other work the wall clock counts the time the thread waits for a
    core; its own CPU time does not.
    """
    n = 1
    while True:
        t0 = time.thread_time()
        for _ in range(n):
            fn()
        if time.thread_time() - t0 > min_time / 5:
            break
        n *= 2
    samples = []
    for _ in range(repeat):
        t0 = time.thread_time()
        for _ in range(n):
            fn()
        samples.append((time.thread_time() - t0) / n * 1e6)
    return {"median_us": float(np.median(samples))}


def update_rows(rounds: int = 3) -> dict[str, dict[str, float]]:
    """Each arm's update from Python (core and not) and its floors, the best of ``rounds``.

    Timed on the thread's CPU clock ([`cpu_timeit`][]); the best of the rounds' medians: on a
    shared machine the load adds, it does not take away.
    """
    out: dict[str, dict[str, float]] = {}
    for name, (robot, surface, q) in bench.arms().items():
        v = np.random.default_rng(0).uniform(-0.5, 0.5, robot.nv)
        F = np.array([5.0])
        best: dict[str, float] = {}
        for _ in range(rounds):
            row = {
                "update_floor_us": cpu_timeit(bench.floor_call(robot, q, v, "nominal-nn"))[
                    "median_us"
                ]
            }
            for on in (False, True):
                _with_core(on)
                ctrl = bench.controller(robot, surface, q, "nominal-nn")
                key = "core" if on else "python"
                row[f"update_{key}_us"] = cpu_timeit(
                    lambda c=ctrl, q=q, v=v, F=F: c.update(0.1, q, v, F)
                )["median_us"]
            row.update(compiled_update(robot, surface, q, v))
            best = {k: min(x, best.get(k, x)) for k, x in row.items()}
        out[name] = best
        print(name, {k: round(x, 2) for k, x in best.items()}, flush=True)
    _with_core(True)
    return out


def main() -> None:
    import sys

    if core.load() is None:
        raise SystemExit("the core is not built: pip install . builds it")
    if len(sys.argv) == 3 and sys.argv[1] == "--update":
        Path(sys.argv[2]).write_text(json.dumps(update_rows(), indent=1) + "\n")
        return
    rows: dict[str, object] = {}
    for name, (robot, surface, q) in bench.arms().items():
        rows[name] = row = per_arm(name, robot, surface, q)
        print(name, {k: round(x, 2) for k, x in row.items()}, flush=True)
    _with_core(True)
    rows["tail"] = tail()
    rows["reproduction_s"] = reproduction()
    _with_core(True)
    (HERE / "core.json").write_text(json.dumps(rows, indent=1) + "\n")
    print(table(rows))  # type: ignore[arg-type]
    print(tail_table(rows["tail"]))  # type: ignore[arg-type]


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
    ctrl = bench.controller(robot, surface, q, "nominal-nn")
    run = run_compiled(PinocchioPlant(robot, surface), ctrl, steps * 1e-3, q)
    assert run.status == "ok", run.status
    out["closed loop (nominal-nn + plant), C++"] = step_summary(run.step_us)
    return out


def tail_table(rows: dict[str, dict[str, float]]) -> str:
    """The tail's markdown table."""
    out = [
        "| panda, 100,000 periods | p50 [us] | p99 [us] | p99.9 [us] | max [us] | > 300 us |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        out.append(
            f"| {name} | {r['p50_us']:.1f} | {r['p99_us']:.1f} | {r['p999_us']:.1f} "
            f"| {r['max_us']:.0f} | {r['over_300_us']} |"
        )
    return "\n".join(out)


def table(rows: dict[str, dict[str, float]]) -> str:
    """The markdown tables of a run: before (Python) and after (the core), with the floors."""
    arms = {k: r for k, r in rows.items() if k not in ("tail", "reproduction_s")}
    out = [
        "| arm | update, Python [us] | with the core [us] | floor [us] | x floor "
        "| compiled update in C++ [us] | its floor in C++ [us] | x floor |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, r in arms.items():
        out.append(
            f"| {name} | {r['update_python_us']:.1f} | {r['update_core_us']:.1f} "
            f"| {r['update_floor_us']:.1f} | {r['update_core_us'] / r['update_floor_us']:.1f}x "
            f"| {r['update_cpp_us']:.2f} | {r['floor_cpp_us']:.2f} "
            f"| {r['update_cpp_us'] / r['floor_cpp_us']:.1f}x |"
        )
    out += [
        "",
        "| arm | plant step, Python [us] | core [us] | floor [us] | RTF sampled, Python "
        "| with the core | floors' RTF | share | compiled loop RTF | share "
        "| RTF continuous, Python | with the core |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in arms.items():
        floor = r["floor_rtf_sampled"]
        out.append(
            f"| {name} | {r['step_python_us']:.1f} | {r['step_core_us']:.1f} "
            f"| {r['plant_floor_us']:.1f} | {r['rtf_sampled_python']:.1f}x "
            f"| {r['rtf_sampled_core']:.1f}x | {floor:.1f}x "
            f"| {r['rtf_sampled_core'] / floor:.0%} | {r['rtf_compiled_loop']:.1f}x "
            f"| {r['rtf_compiled_loop'] / floor:.0%} | {r['rtf_continuous_python']:.1f}x "
            f"| {r['rtf_continuous_core']:.1f}x |"
        )
    out += [
        "",
        "| arm | 2 threads / 1, plant steps | 2 threads / 1, compiled loops |",
        "|---|---|---|",
    ]
    for name, r in arms.items():
        out.append(
            f"| {name} | {r['threads_2_per_s'] / r['threads_1_per_s']:.2f}x "
            f"| {r['loop_threads_2_per_s'] / r['loop_threads_1_per_s']:.2f}x |"
        )
    rep = rows["reproduction_s"]
    out += ["", f"Reproduction (`reproduce`, in-process): {rep['python']:.1f} s without the "
            f"core, {rep['core']:.1f} s with it."]  # fmt: skip
    return "\n".join(out)


if __name__ == "__main__":
    main()
