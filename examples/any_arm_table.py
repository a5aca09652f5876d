"""Every example arm with the known model and with the network on a 30 %-off nominal model.

Prints the Markdown table of the README (force error RMS and position error RMS after
the first second, each example pressing 10 N and sliding at 10 cm/s) and writes it to
``out/any_arm/table.md``. Run: ``python examples/any_arm_table.py [--duration S]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hybridnn.files import atomic_write_text
from hybridnn.scenarios.build import load_scenario, run_scenario
from hybridnn.simulation.metrics import compute_metrics

HERE = Path(__file__).resolve().parent
EXAMPLES = [
    "three_link_wall",
    "panda_table_circle",
    "ur5_tilted_plane",
    "xarm7_vertical_wall",
    "own_urdf_perturbed",
]
VARIANTS = {
    "known": ["controller.compensator='known'"],
    "nominal-nn, masses -30 %": [
        "controller.compensator='nominal-nn'",
        "controller.mass_scale=0.7",
    ],
    "nominal, masses -30 %": ["controller.compensator='nominal'", "controller.mass_scale=0.7"],
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None, help="override [s]")
    parser.add_argument("--out", default="out/any_arm", help="output folder")
    parser.add_argument(
        "--mode",
        choices=["continuous", "sampled"],
        default=None,
        help="override every example's [simulation] mode (sampled: a 1 kHz digital loop)",
    )
    args = parser.parse_args()
    lines = [
        "| example | controller | status | force err RMS [N] | force err max [N] | "
        "pos err RMS [mm] | torque peak [N m] | wall [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in EXAMPLES:
        for label, overrides in VARIANTS.items():
            sets = [*overrides, f"simulation.mode='{args.mode}'"] if args.mode else overrides
            scenario = load_scenario(HERE / f"{name}.toml", sets)
            traj = run_scenario(scenario, duration=args.duration)
            m = compute_metrics(traj, window_start=scenario.top.settle)
            row = (
                f"| {name} | {label} | {m['status']} | {m['force_error_rms']:.2g} | "
                f"{m['force_error_max']:.2g} | "
                f"{1e3 * m['position_error_rms']:.2g} | {m['torque_peak']:.1f} | "
                f"{m['wall_time']:.1f} |"
            )
            if m["status"] == "failed":
                row = f"| {name} | {label} | failed: {m['reason']} | | | | | |"
            print(row, flush=True)
            lines.append(row)
    atomic_write_text(Path(args.out) / "table.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
