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

On a curved surface (``--part sphere``): the ur5 with a 0.8 kg tool slides up a ball
(examples/ur5_sphere_wrist.toml: the normal turns 40 deg in 3 s), the force measured along
the local normal at the tool, with the library's sensor (no offset, noise or filter) and
with the electronics above; "start normal" splits the same reading along the path's starting
normal instead (what the sensor did before), to show what that costs. Its errors are the
plant's own contact force against Fd after the scenario's ``settle``, and the largest
difference between the measured and the true force after the first 0.2 s.

The start (``--part start``): the first command against the torque that holds the arm with
the tool (Pinocchio's gravity of the arm carrying it), MuJoCo's acceleration at rest under it,
and the network's weight norm at t = 0 with and without the tool, on the ur5's plane.
Run: ``python examples/wrist_sensor.py [--duration 3] [--part table|sphere|start|identify]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from hybridnn.model.tool import identify_tool
from hybridnn.model.wrist import Tool, WristMount
from hybridnn.scenarios.build import build_scenario, load_scenario, run_scenario
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.plant import ArmPlant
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
SPHERE = HERE / "ur5_sphere_wrist.toml"
#: The sphere's sensor variants: the library's (clean), with the electronics of SENSOR.
ELECTRONICS = {"none": [], "2 N offset, 0.05 N noise, 100 Hz": SENSOR[3:6]}
PARTS = ("table", "sphere", "start", "identify")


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


def sphere_table(duration: float) -> None:
    """The ur5 up the ball: the force along the local normal, and along the start's."""
    print(
        "\n| plant | compensator | electronics | normal | status | normal turned [deg] "
        "| force err RMS [N] | peak force [N] | max abs(F measured - F) after 0.2 s [N] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for plant in ("pinocchio", "mujoco"):
        for compensator in ("known", "nominal-nn"):
            for electronics, extra in ELECTRONICS.items():
                for normal in ("local", "start normal"):
                    sets = [
                        *extra,
                        f"simulation.plant='{plant}'",
                        f"controller.compensator='{compensator}'",
                    ]
                    cells = sphere_row(sets, normal == "start normal", duration)
                    print(f"| {plant} | {compensator} | {electronics} | {normal} | {cells} |")


def sphere_row(sets: list[str], start_normal: bool, duration: float) -> str:
    """One sphere run's cells, from the status on."""
    scenario = load_scenario(SPHERE, sets)
    built = build_scenario(scenario, duration)
    if start_normal:  # the same sensor, its force split along the path's starting normal
        plant, s = built.plant, scenario.simulation
        assert isinstance(plant, ArmPlant)  # the library's plants
        plant.wrist = scenario.sensor.channel(
            plant.robot,
            built.hybrid.surface.normals,
            s.period,
            scenario.faults.bad_sample_rate,
            scenario.faults.seed,
        )
    traj = run_scenario(scenario, duration=duration, built=built)
    m = compute_metrics(traj)
    status = m["status"] if m["status"] == "ok" else f"{m['status']}: {m['reason']}"
    u = traj.position[[0, -1]] - np.asarray(scenario.surface.center)
    turned = np.degrees(np.arccos(u[0] @ u[1] / np.linalg.norm(u[0]) / np.linalg.norm(u[1])))
    after = traj.t >= 0.2
    gap = np.abs(traj.force_measured[after] - traj.force[after]).max()
    return (
        f"{status} | {turned:.1f} | {m['force_error_rms']:.3g} | {m['force_peak']:.4g} | {gap:.3g}"
    )


def start_table() -> None:
    """The first command and the network's start on the ur5's plane, with and without the tool."""
    _, frame, com = ARMS["ur5"]
    tool = Tool(0.8, tuple(com), (0.002, 0.002, 0.001))
    with_tool = [
        "sensor.type='wrist'",
        f"sensor.frame='{frame}'",
        f"sensor.tool_mass={tool.mass}",
        f"sensor.tool_com={com}",
        f"sensor.tool_inertia={list(tool.inertia)}",
    ]
    print(
        "\n| plant | compensator | tool | max abs(tau(0) - holding torque) [N m] "
        "| max abs(q'' at rest under tau(0)) [rad/s^2] | weight norm W at t = 0 |"
    )
    print("|---|---|---|---|---|---|")
    for plant in ("pinocchio", "mujoco"):
        for compensator in ("nn", "nominal-nn"):
            for mass in (0.8, 0.0):
                sets = [
                    *with_tool[:2],
                    *(with_tool[2:] if mass else []),
                    f"simulation.plant='{plant}'",
                    f"controller.compensator='{compensator}'",
                ]
                scenario = load_scenario(HERE / ARMS["ur5"][0], sets)
                built = build_scenario(scenario, 0.01)
                traj = run_scenario(scenario, duration=0.003, built=built)
                arm, q0 = built.hybrid.robot, built.q0
                rest = np.zeros(arm.nv)
                bare = build_scenario(load_scenario(HERE / ARMS["ur5"][0]), 0.01).hybrid.robot
                carrying = bare.copy(payload=WristMount(bare, frame, tool=tool).payload())
                holding = (carrying if mass else bare).terms(q0, rest).G
                contact = built.plant.contact(q0, 0.0, rest)
                still = built.plant.acceleration(q0, rest, traj.tau[0], 0.0, contact)
                print(
                    f"| {plant} | {compensator} | {mass:g} kg "
                    f"| {np.abs(traj.tau[0] - holding).max():.2g} | {np.abs(still).max():.2g} "
                    f"| {traj.diagnostics['weight_norm_W'][0]:.4g} |",
                    flush=True,
                )


def identification(arm: str, postures: int = 5, seed: int = 1) -> None:
    """The tool's mass and centre of mass from the simulated sensor at static postures."""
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
    parser.add_argument("--part", choices=PARTS, action="append", help="a part (default: all)")
    args = parser.parse_args()
    parts = args.part or PARTS
    if "table" in parts:
        table(args.duration)
    if "sphere" in parts:
        sphere_table(args.duration)
    if "start" in parts:
        start_table()
    if "identify" in parts:
        for arm in ARMS:
            identification(arm)


if __name__ == "__main__":
    main()
