"""Missed and late control cycles, as a real torque interface has them, against the errors.

The panda traces its circle on the table (``examples/panda_table_circle.toml``, the
library's defaults: nominal-nn, 1 kHz). A missed cycle's command is dropped and the arm
keeps the last torque it received; misses come in bursts; 20 in a row stop the run (as
they stop the arm); a delay holds every command back by whole periods. The table gives,
per setting, the run's status, the force error's RMS (after the first second) and the
peak force of the whole run, and the position error's RMS.
Run: ``python examples/timing_faults.py [--duration 4]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hybridnn.scenarios.build import load_scenario, run_scenario
from hybridnn.simulation.metrics import compute_metrics

SCENARIO = Path(__file__).resolve().parent / "panda_table_circle.toml"
#: The settings: miss rate (bursts started per cycle), burst length, delay [periods].
SETTINGS = [
    (0.0, 1, 0),
    (0.001, 1, 0),
    (0.01, 1, 0),
    (0.05, 1, 0),
    (0.01, 5, 0),
    (0.01, 10, 0),
    (0.01, 19, 0),
    (0.001, 20, 0),
    (0.0, 1, 1),
    (0.0, 1, 2),
    (0.0, 1, 5),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=4.0, help="simulated time [s]")
    args = parser.parse_args()
    print(
        "| miss rate | burst [cycles] | delay [periods] | cycles missed | status "
        "| force err RMS [N] | peak force [N] | pos err RMS [mm] |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for rate, burst, delay in SETTINGS:
        sets = [
            f"faults.miss_rate={rate}",
            f"faults.miss_burst={burst}",
            f"faults.command_delay={delay}",
            "settle=1.0",
        ]
        scenario = load_scenario(SCENARIO, sets)
        traj = run_scenario(scenario, duration=args.duration)
        m = compute_metrics(traj)
        missed = scenario.faults.link().schedule(int(round(args.duration * 1000))).sum()
        status = m["status"] if m["status"] != "failed" else f"failed: {m['reason']}"
        print(
            f"| {rate:g} | {burst} | {delay} | {missed} | {status} | {m['force_error_rms']:.3g} "
            f"| {m['force_peak']:.4g} | {1e3 * m['position_error_rms']:.3g} |"
        )


if __name__ == "__main__":
    main()
