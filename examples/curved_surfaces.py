"""Curved surfaces on both plants: a sphere, a pipe, a height map, one known only roughly.

The panda polishes a sphere (radius 0.15 m, 10 N, a circle of latitude), the ur5 wipes the
outside of a pipe (radius 0.1 m, a helix), the xarm7 slides over a height map with a 2 cm
bump; each in a pose task whose tool follows the local normal, with the known model and
nominal-nn, on the built-in plant and on MuJoCo, sampled at 1 kHz. Then the panda is told
only the plane tangent at the start of the sphere and estimates the normal from its 6-axis
wrench (``[controller] normal_estimate``), with surface friction. The table gives each
run's status, the force error's RMS and the position error's RMS along the free
directions after ``settle`` (0.5 s), the peak force of the whole run and the peak
|tau| / effort. Run: ``python examples/curved_surfaces.py [--duration 3]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from hybridnn import HybridNNError
from hybridnn.scenarios.build import load_scenario, run_scenario
from hybridnn.simulation.metrics import compute_metrics

HERE = Path(__file__).resolve().parent
#: (scenario, surface, path, extra settings)
CASES = [
    ("panda_sphere_polish", "sphere r 0.15 m", "circle of latitude 60 deg", []),
    ("ur5_pipe_helix", "cylinder r 0.1 m", "helix", []),
    ("xarm7_heightmap_bump", "height map, 2 cm bump", "line over the bump", []),
    ("panda_unknown_sphere", "sphere, told its tangent plane, mu 0.2", "line, 5 cm/s", []),
]
PLANTS = ("pinocchio", "mujoco")
COMPENSATORS = ("known", "nominal-nn")


def row(
    name: str, surface: str, path: str, extra: list[str], comp: str, plant: str, duration: float
) -> str:
    """One run's row of the table."""
    sets = [*extra, f"controller.compensator='{comp}'", f"simulation.plant='{plant}'", "settle=0.5"]
    arm = name.split("_")[0]
    try:
        scenario = load_scenario(HERE / f"{name}.toml", sets)
        traj = run_scenario(scenario, duration=duration)
        m = compute_metrics(traj)
    except HybridNNError as exc:
        reason = str(exc).split(": ", 2)[-1]
        return f"| {arm} | {surface} | {path} | {comp} | {plant} | refused: {reason} | | | | | |"
    status = m["status"] if m["status"] == "ok" else f"{m['status']}: {m['reason']}"
    travel = 100 * float(np.linalg.norm(np.diff(traj.x, axis=0), axis=1).sum())
    return (
        f"| {arm} | {surface} | {path} | {comp} | {plant} | {status} | {travel:.3g} "
        f"| {m['force_error_rms']:.2g} | {m['force_peak']:.4g} "
        f"| {1e3 * m['position_error_rms']:.2g} | {m['effort_used']:.2f} |"
    )


def how_far(duration: float = 5.0, band: float = 0.02) -> str:
    """How far the unknown-sphere case slides before its force leaves ``band`` of Fd."""
    scenario = load_scenario(HERE / "panda_unknown_sphere.toml", ["settle=0.5"])
    traj = run_scenario(scenario, duration=duration)
    travel = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(traj.x, axis=0), axis=1))]
    error = np.abs(traj.force[:, 0] - traj.force_desired[:, 0])
    out = np.flatnonzero((error > band * traj.force_desired[:, 0]) & (traj.t > 0.5))
    if not out.size:
        return f"within {100 * band:g} % of Fd for all {100 * travel[-1]:.3g} cm ({duration:g} s)"
    k = int(out[0])
    m = compute_metrics(traj)
    told = scenario_told_normal(traj)
    n = traj.x[k] - np.asarray(traj.meta["surface"]["center"])
    angle = np.degrees(np.arccos(-told @ n / np.linalg.norm(n)))
    return (
        f"within {100 * band:g} % of Fd for {100 * travel[k]:.3g} cm of sliding (t = "
        f"{traj.t[k]:.3g} s), where the true normal is {angle:.3g} deg from the told one; "
        f"over the whole {duration:g} s: {m['status']} ({m['reason'] or 'within its limits'}), "
        f"peak force {m['force_peak']:.3g} N"
    )


def scenario_told_normal(traj: object) -> np.ndarray:
    """The normal of the plane the controller was told (the sphere's at the path's start)."""
    surface = traj.meta["surface"]  # type: ignore[attr-defined]
    return np.asarray(surface["normal"], dtype=float)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time [s]")
    args = parser.parse_args()
    print(
        "| arm | surface | path | compensator | plant | status | travel [cm] | force err RMS [N] "
        "| peak force [N] | pos err RMS [mm] | peak tau / effort |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, surface, path, extra in CASES:
        for plant in PLANTS:
            for comp in COMPENSATORS:
                print(row(name, surface, path, extra, comp, plant, args.duration), flush=True)
    print(f"\nThe sphere told as its tangent plane (nominal-nn, built-in plant): {how_far()}")


if __name__ == "__main__":
    main()
