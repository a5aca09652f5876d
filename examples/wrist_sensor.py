"""A wrist force/torque sensor with a 1 kg tool below it: compensation and zeroing on and off.

The sensor reads what a real one does (``[sensor] type = "wrist"``): the tool's weight and
inertial wrench besides the contact, in its own axes, through a 100 Hz first-order
low-pass, with a 2 N offset on each axis and 0.05 N of noise. "on": the sensor is zeroed
at the start posture (off the surface) and the tool's wrench is removed (Pinocchio)
before the law uses the reading; "gravity only": its inertial wrench is left in; "off": the
reading is taken for the contact. Two arms, each with its flange sensor: the panda tracing
its circle on the table and the ur5 sliding on its tilted plane, on the built-in plant and
on MuJoCo (the tool a body of the arm in both), 1 kHz sampled control, the known model and
nominal-nn. The table gives the run's status, the force error's RMS
after the first second, the peak force of the whole run, the position error's RMS and the
peak |tau| over the URDF's effort. Then the tool is identified from the sensor's readings
at five static postures ([`identify_tool`][hybridnn.model.tool.identify_tool]).
Run: ``python examples/wrist_sensor.py [--duration 3]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from hybridnn.model.tool import identify_tool
from hybridnn.scenarios.build import load_scenario, run_scenario
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.wrist_sensor import WristChannel

HERE = Path(__file__).resolve().parent
#: The arms: scenario, the sensor's frame, the tool's centre of mass in it [m].
ARMS = {
    "panda": ("panda_table_circle.toml", "panda_hand", [0.0, 0.0, 0.06]),
    "ur5": ("ur5_tilted_plane.toml", "wrist_3_link", [0.0, 0.05, 0.0]),
}
SENSOR = [
    "sensor.type='wrist'",
    "sensor.tool_mass=1.0",
    "sensor.tool_inertia=[0.002,0.002,0.001]",
    "sensor.noise=0.05",
    "sensor.bandwidth=100.0",
    "sensor.offset=2.0",
    "settle=1.0",
]
MODES = {
    "on": [],
    "gravity only": ["sensor.inertial=false"],
    "off": ["sensor.compensate=false", "sensor.zero=false"],
}


def arm_sets(arm: str) -> list[str]:
    """The ``--set`` options of an arm's sensor."""
    _, frame, com = ARMS[arm]
    return [*SENSOR, f"sensor.frame='{frame}'", f"sensor.tool_com={com}"]


def table(duration: float) -> None:
    """The runs' table."""
    print(
        "| arm | plant | compensator | compensation | status | force err RMS [N] "
        "| peak force [N] | pos err RMS [mm] | peak tau / effort |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for arm, (file, _, _) in ARMS.items():
        for plant in ("pinocchio", "mujoco"):
            for compensator in ("known", "nominal-nn"):
                for mode, extra in MODES.items():
                    print(row(arm, file, plant, compensator, mode, extra, duration), flush=True)


def row(
    arm: str, file: str, plant: str, compensator: str, mode: str, extra: list[str], duration: float
) -> str:
    """One run's row."""
    sets = [
        *arm_sets(arm),
        *extra,
        f"controller.compensator='{compensator}'",
        f"simulation.plant='{plant}'",
    ]
    m = compute_metrics(run_scenario(load_scenario(HERE / file, sets), duration=duration))
    status = m["status"] if m["status"] == "ok" else f"{m['status']}: {m['reason']}"
    return (
        f"| {arm} | {plant} | {compensator} | {mode} | {status} | {m['force_error_rms']:.3g} "
        f"| {m['force_peak']:.4g} | {1e3 * m['position_error_rms']:.3g} | {m['effort_used']:.2f} |"
    )


def identification(arm: str, postures: int = 5, seed: int = 1) -> None:
    """The tool's mass and centre of mass from the simulated sensor at static postures."""
    from hybridnn.scenarios.build import build_scenario

    built = build_scenario(load_scenario(HERE / ARMS[arm][0], arm_sets(arm)))
    plant = built.plant
    rng = np.random.default_rng(seed)
    rotations, readings = [], []
    for _ in range(postures):
        q = built.q0 + 0.5 * rng.standard_normal(plant.nv)
        sensor = plant.sensor()
        assert isinstance(sensor, WristChannel)  # [sensor] type = "wrist"
        rest = np.zeros(plant.nv)
        readings.append(np.mean([sensor.read(q, rest, rest) for _ in range(200)], axis=0))
        rotations.append(sensor.mount.rotation(q))
    est = identify_tool(rotations, readings, plant.robot.gravity)
    print(
        f"\n{arm}: identified from {postures} static postures (200 readings each): "
        f"mass {est.mass:.4f} kg (made with 1), com {np.round(est.com, 4).tolist()} m "
        f"(made with {ARMS[arm][2]}), force offset {np.round(est.force_offset, 3).tolist()} N "
        "(made with 2 on each axis)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time [s]")
    args = parser.parse_args()
    table(args.duration)
    for arm in ARMS:
        identification(arm)


if __name__ == "__main__":
    main()
