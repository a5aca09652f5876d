"""A network started from what a previous run learned, against a cold start.

The panda traces its circle on the table (``examples/panda_table_circle.toml``) with the
network alone and with a 30 %-light nominal model plus the network, sampled at 1 kHz: a
first run of ``--learn`` seconds writes its weights; the same task then runs from them and
from the usual starts (zero weights, as the paper's; the held torque, the library's
default), and the table compares the peak force of the
whole run, the time after which the force stays within 1 % of Fd, and the force error's
RMS and the position error's over the first second.
Run: ``python examples/warm_start.py [--learn 4] [--duration 3]``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from hybridnn.scenarios.build import load_scenario, run_scenario
from hybridnn.simulation.metrics import compute_metrics, force_error, position_error
from hybridnn.simulation.run_folder import write_run

SCENARIO = Path(__file__).resolve().parent / "panda_table_circle.toml"
#: The compensators compared: label -> controller keys.
COMPENSATORS = {
    "nn": ["controller.compensator='nn'"],
    "nominal-nn, masses -30 %": [
        "controller.compensator='nominal-nn'",
        "controller.mass_scale=0.7",
    ],
}


def row(label: str, start: str, sets: list[str], duration: float) -> str:
    """One line of the table: a run of ``duration`` seconds with these keys."""
    traj = run_scenario(load_scenario(SCENARIO, sets), duration=duration)
    m = compute_metrics(traj)
    first = traj.t < 1.0
    rms = float(np.sqrt(np.mean(force_error(traj)[first] ** 2)))
    pos = 1e3 * float(np.sqrt(np.mean(position_error(traj)[first] ** 2)))
    settle = "-" if m["settle_time"] is None else f"{m['settle_time']:.3f}"
    return (
        f"| {label} | {start} | {m['status']} | {m['force_peak']:.4g} | {settle} | {rms:.3g} | "
        f"{pos:.3g} | {m['force_error_rms']:.3g} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--learn", type=float, default=4.0, help="the first run's time [s]")
    parser.add_argument("--duration", type=float, default=3.0, help="the compared runs [s]")
    args = parser.parse_args()
    print(
        "| compensator | start | status | peak force [N] | within 1 % from t [s] "
        "| force err RMS, first 1 s [N] | pos err RMS, first 1 s [mm] "
        "| force err RMS after settle [N] |"
    )
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for label, sets in COMPENSATORS.items():
            first = run_scenario(load_scenario(SCENARIO, sets), duration=args.learn)
            folder = Path(tmp) / label.split(",")[0]
            write_run(first, folder)
            weights = [f"network.weights={json.dumps(str(folder))}"]
            zero = sets + ["controller.held_torque='none'"]
            print(row(label, "cold, zero weights (the paper's)", zero, args.duration))
            print(row(label, "cold, held torque (the default)", sets, args.duration))
            print(row(label, f"warm ({args.learn:g} s learned)", sets + weights, args.duration))


if __name__ == "__main__":
    main()
