"""How close to a singularity the controller stays usable.

The paper's arm presses 20 N on its wall and slides up at 5 cm/s toward the edge of
its workspace (the wall at x1 = 0.61 m leaves the reach of the 0.864 m arm at
x2 = 0.612 m), with the known model, for 6.4 s: as far as the path check lets it go (a
longer run is refused before it starts, the path leaving the reach). The damped
pseudo-inverse takes over when the smallest singular value of J drops below the threshold.
The script prints the errors in windows of rising condition number and plots them
against time and condition.
Run: ``python examples/singularity_study.py [--out DIR]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hybridnn.scenarios.build import parse_scenario, run_scenario  # noqa: E402
from hybridnn.simulation.metrics import force_error, position_error  # noqa: E402
from hybridnn.simulation.trajectory import Trajectory  # noqa: E402

SCENARIO = {
    "name": "singularity_study",
    "duration": 7.0,
    "robot": {"urdf": "two_link_planar", "frame": "tool", "task": "planar"},
    "surface": {"point": [0.61, 0.0], "normal": [1.0, 0.0], "stiffness": 1e4},
    "force": {"desired": 20.0},
    "motion": {"type": "line", "start": [0.61, 0.3], "direction": [0.0, 1.0], "speed": 0.05},
    "controller": {"compensator": "known", "lambda": 100.0, "kd": 200.0},
}


def study(threshold: float = 0.02, duration: float = 6.4) -> tuple[Trajectory, list[str]]:
    """The run and its table: one row per window of condition number (after the first second)."""
    scenario = dict(SCENARIO, duration=duration)
    scenario["controller"] = dict(
        SCENARIO["controller"], damping_threshold=threshold, max_damping=threshold
    )
    traj = run_scenario(parse_scenario(scenario, "singularity_study"))
    fe, pe = force_error(traj), position_error(traj)
    rows = [
        "| condition of J | t [s] | q2 [deg] | max force err [N] | max pos err [mm] | "
        "max damping | max torque [N m] |",
        "|---|---|---|---|---|---|---|",
    ]
    edges = [1, 10, 30, 100, 300, 1e3, 1e4, np.inf]
    after = traj.t > 1.0
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = after & (traj.diagnostics["condition"] >= lo) & (traj.diagnostics["condition"] < hi)
        if not sel.any():
            continue
        rows.append(
            f"| {lo:g} - {hi:g} | {traj.t[sel][0]:.2f}-{traj.t[sel][-1]:.2f} | "
            f"{np.degrees(traj.q[sel, 1]).min():.1f} | {fe[sel].max():.3g} | "
            f"{1e3 * pe[sel].max():.3g} | {traj.diagnostics['damping'][sel].max():.3g} | "
            f"{np.abs(traj.tau[sel]).max():.1f} |"
        )
    return traj, rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/singularity", help="output folder")
    parser.add_argument("--threshold", type=float, default=0.02, help="damping threshold [m/rad]")
    parser.add_argument(
        "--duration",
        type=float,
        default=6.4,
        help="simulated time [s] (the path's reach ends at 6.4)",
    )
    args = parser.parse_args()
    traj, rows = study(args.threshold, args.duration)
    fe, pe = force_error(traj), position_error(traj)
    print(f"status: {traj.meta['status']} {traj.meta['reason']}")
    print("\n".join(rows))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    axes[0].semilogy(traj.t, traj.diagnostics["condition"], label="condition of J")
    axes[0].semilogy(
        traj.t, np.maximum(traj.diagnostics["damping"], 1e-6), label="damping mu (floor 1e-6)"
    )
    axes[0].legend(loc="upper left")
    axes[1].semilogy(traj.t, np.maximum(fe, 1e-14), color="C3")
    axes[1].set_ylabel("|F - Fd| [N]")
    axes[2].semilogy(traj.t, np.maximum(pe, 1e-14), color="C2")
    axes[2].set_ylabel("position err [m]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.4)
    axes[0].set_title("Sliding toward the edge of the workspace (known model)")
    fig.tight_layout()
    fig.savefig(out / "singularity.png", dpi=110)
    print(f"wrote {out / 'singularity.png'}")


if __name__ == "__main__":
    main()
