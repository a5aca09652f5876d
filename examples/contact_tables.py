"""The first touch, a wrong model and a plant that is not the model: three tables.

1. First contact on the panda circle (``examples/panda_table_circle.toml``), each
   compensator, from rest on the table and from 1 cm and 5 cm above it: peak force, its
   time, the time to settle within 1 % of Fd, force RMS after 1 s; with the library's
   defaults, and with the paper's start and law (zero weights, no touch cap).
2. A tool the model does not know: the plant carries a 0.76 kg point mass at the tool
   (``[faults] payload_mass``), the controller's model not; force RMS after 1 s, with the
   force integral (the default) and without.
3. Joints that are not the model's: rotor inertia and viscous friction in the plant only
   (``[joints] armature``, ``damping``), on the panda circle and the ur5 tilted plane.

Every run is a 1 kHz digital controller. Run: ``python examples/contact_tables.py
[--duration 6]``; it prints the three Markdown tables.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hybridnn.scenarios.build import load_scenario, run_scenario
from hybridnn.simulation.metrics import compute_metrics

EXAMPLES = Path(__file__).resolve().parent
PANDA = EXAMPLES / "panda_table_circle.toml"
UR5 = EXAMPLES / "ur5_tilted_plane.toml"
COMPENSATORS = ("known", "nominal-nn", "nn")
PAPER_START = ["controller.held_torque='none'", "controller.touch_speed='none'"]


def _metrics(path: Path, sets: list[str], duration: float) -> dict:
    traj = run_scenario(load_scenario(path, [*sets, f"duration={duration}"]))
    return compute_metrics(traj, window_start=1.0)


def _fmt(value: float | None, spec: str = ".3g") -> str:
    return "never" if value is None else format(value, spec)


def first_contact(duration: float) -> str:
    lines = [
        "| compensator | start | settings | status | peak force [N] | at t [s] | "
        "within 1 % from t [s] | force RMS [N] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for comp in COMPENSATORS:
        for start, offset in (("rest", 0.0), ("1 cm", 0.01), ("5 cm", 0.05)):
            for label, extra in (("defaults", []), ("paper's start", PAPER_START)):
                sets = [f"controller.compensator='{comp}'", f"faults.start_offset={offset}"]
                sets += [*extra, "simulation.max_force='none'"]  # the peak, not a stop
                m = _metrics(PANDA, sets, duration)
                lines.append(
                    f"| {comp} | {start} | {label} | {m['status']} | {m['force_peak']:.3g} | "
                    f"{m['force_peak_time']:.3g} | {_fmt(m['settle_time'])} | "
                    f"{m['force_error_rms']:.2g} |"
                )
    return "\n".join(lines)


def wrong_model(duration: float) -> str:
    lines = [
        "| compensator | force integral | status | force RMS [N] | within 1 % from t [s] |",
        "|---|---|---|---|---|",
    ]
    for comp in ("known", "nominal-nn"):
        for label, extra in (("on (default)", []), ("off", ["controller.force_integral='none'"])):
            sets = [f"controller.compensator='{comp}'", "faults.payload_mass=0.76", *extra]
            m = _metrics(PANDA, sets, duration)
            lines.append(
                f"| {comp} | {label} | {m['status']} | {m['force_error_rms']:.2g} | "
                f"{_fmt(m['settle_time'])} |"
            )
    return "\n".join(lines)


def joints_not_in_model(duration: float) -> str:
    lines = [
        "| example | compensator | network | status | force RMS [N] | within 1 % from t [s] | "
        "peak force / Fd |",
        "|---|---|---|---|---|---|---|",
    ]
    joints = ["joints.armature=0.1", "joints.damping=1.0"]
    for path in (PANDA, UR5):
        for comp in COMPENSATORS:
            for hidden in (5, 20) if comp != "known" else (5,):
                sets = [f"controller.compensator='{comp}'", *joints, f"network.hidden={hidden}"]
                m = _metrics(path, sets, duration)
                net = "-" if comp == "known" else f"{hidden} hidden"
                lines.append(
                    f"| {path.stem} | {comp} | {net} | {m['status']} | "
                    f"{m['force_error_rms']:.2g} | {_fmt(m['settle_time'])} | "
                    f"{m['force_peak_ratio']:.3f} |"
                )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=6.0, help="per run [s]")
    args = parser.parse_args()
    print("First contact (panda circle):\n")
    print(first_contact(args.duration))
    print("\nA 0.76 kg tool the model does not know (panda circle):\n")
    print(wrong_model(args.duration))
    print("\nRotor inertia 0.1 kg m^2 and damping 1 N m s/rad per joint, in the plant only:\n")
    print(joints_not_in_model(args.duration))


if __name__ == "__main__":
    main()
