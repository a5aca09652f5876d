"""The tail of a control step in a loop of one's own: what trips a real arm.

A user's loop on the panda's circle (``examples/panda_table_circle.toml``, nominal-nn, the
library's defaults, 1 kHz): each step reads the built-in plant's contact, calls
``ctrl.step`` (timed alone, ``time.perf_counter_ns``) and steps the plant. Run as is, then
inside [`steady_loop`][hybridnn.control.timing.steady_loop] (the garbage collector's work
done before the loop and kept out of it), after ``warm_up``. The table gives p50, p99,
p99.9 and max, and the steps over 300 us and over 1 ms; ``benchmarks/tail.json`` keeps it.
Run: ``python benchmarks/tail.py [--steps 100000]``.
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

import numpy as np

from hybridnn import StepTimer, steady_loop
from hybridnn.control.interface import Measurement
from hybridnn.scenarios.build import build_scenario, load_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "examples" / "panda_table_circle.toml"
RESULTS = Path(__file__).resolve().parent / "tail.json"
#: The goal on the development machine (panda, nominal-nn, 100,000 steps) [us].
GOAL = {"p999_us": 150.0, "max_us": 400.0}


def own_loop(steps: int, steady: bool) -> dict[str, float]:
    """Time ``steps`` control steps of a user's loop; the summary of their times."""
    scenario = load_scenario(SCENARIO, ["controller.compensator='nominal-nn'"])
    built = build_scenario(scenario, duration=min(steps * 1e-3, scenario.duration))
    plant, ctrl = built.plant, built.controller
    q, v = built.q0.copy(), np.zeros(plant.nv)
    ctrl.warm_up(q)
    ctrl.reset()
    timer, sensor, period = StepTimer(), plant.sensor(), ctrl.period
    start = q.copy()
    with steady_loop() if steady else _nothing():
        for k in range(steps):
            t = (k % int(round(scenario.duration / period))) * period  # the circle, again
            if k and t == 0.0:  # one more lap: from the start again, as a new task
                q, v = start.copy(), np.zeros(plant.nv)
                ctrl.reset()
            contact = plant.contact(q, t, v)
            measured, wrench = sensor(contact.force, contact.wrench)
            m = Measurement(t, q, v, measured, wrench)
            with timer:
                out = ctrl.step(m)
            q, v = plant.step(q, v, out.tau, t, period, contact)
    return timer.summary()


class _nothing:  # noqa: N801 - a context manager that does nothing
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def table(result: dict) -> str:
    """The docs' table of ``tail.json`` (a test keeps docs/benchmarks.md equal to it)."""
    lines = [
        f"{result['steps']} steps of `ctrl.step` in a loop of one's own, panda, nominal-nn, "
        f"1 kHz ({result['machine']}):",
        "",
        "| loop | p50 [us] | p99 [us] | p99.9 [us] | max [us] | steps > 300 us | steps > 1 ms |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, s in result["runs"].items():
        lines.append(
            f"| {label} | {s['p50_us']:.0f} | {s['p99_us']:.0f} | {s['p999_us']:.0f} "
            f"| {s['max_us']:.0f} | {s['over_300_us']} | {s['over_1000_us']} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000, help="control steps timed")
    args = parser.parse_args()
    result = {
        "steps": args.steps,
        "machine": f"{platform.machine()}, {__import__('os').cpu_count()} CPUs",
        "runs": {
            "as is": own_loop(args.steps, steady=False),
            "steady_loop()": own_loop(args.steps, steady=True),
        },
    }
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")
    print(table(result))
    steady = result["runs"]["steady_loop()"]
    met = all(steady[k] <= v for k, v in GOAL.items())
    print(f"goal (p99.9 <= {GOAL['p999_us']:g} us, max <= {GOAL['max_us']:g} us): "
          f"{'met' if met else 'not met'}")  # fmt: skip


if __name__ == "__main__":
    main()
