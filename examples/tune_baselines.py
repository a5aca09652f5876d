"""The gain search behind the baselines' defaults (README, "Side by side").

Runs Raibert-Craig and impedance control on the paper's case (6 s, known model, errors
after 2 s) over a coarse grid and prints each result, best first.
Run: ``python examples/tune_baselines.py``.
"""

from __future__ import annotations

import itertools
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from hybridnn.control.cartesian import CartesianGains
from hybridnn.control.impedance import ImpedanceController
from hybridnn.control.raibert_craig import RaibertCraigController
from hybridnn.scenarios.build import build_scenario, load_scenario
from hybridnn.simulation.loop import simulate
from hybridnn.simulation.metrics import compute_metrics

SCENARIO = Path(__file__).resolve().parent / "paper_wall.toml"
RC_GRID = list(
    itertools.product([20.0, 30.0, 40.0], [1.0, 2.0], [0.2, 1.0, 3.0], [5.0, 30.0, 100.0])
)
IMP_GRID = list(itertools.product([20.0, 30.0, 40.0], [1.0, 2.0], [1e3, 3e3, 1e4]))


def _run(job: tuple) -> tuple:
    kind, params, duration = job
    settle = min(2.0, duration / 3)
    scenario = load_scenario(SCENARIO, [f"duration={duration}", f"settle={settle}"])
    b = build_scenario(scenario)
    h, robot = b.controller, b.plant.robot
    gains = CartesianGains(params[0], params[1])
    if kind == "raibert-craig":
        extra = {"kf": params[2], "ki": params[3]}
        cls = RaibertCraigController
    else:
        extra = {"normal_stiffness": params[2]}
        cls = ImpedanceController
    ctrl = cls(
        robot.copy(), h.surface, h.force_ref, h.motion_ref, robot, b.q0, gains=gains, **extra
    )
    traj = simulate(b.plant, ctrl, duration, b.q0, mode="sampled")  # type: ignore[arg-type]
    m = compute_metrics(traj, window_start=settle)
    return kind, params, m["status"], m["force_error_rms"], 1e3 * m["position_error_rms"]


def main() -> None:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=6.0, help="simulated time [s]")
    parser.add_argument("--first", type=int, default=None, help="only the first N of each grid")
    args = parser.parse_args()
    rc, imp = RC_GRID[: args.first], IMP_GRID[: args.first]
    jobs = [("raibert-craig", p, args.duration) for p in rc]
    jobs += [("impedance", p, args.duration) for p in imp]
    with ProcessPoolExecutor() as pool:
        results = list(pool.map(_run, jobs))
    for kind in ("raibert-craig", "impedance"):
        rows = sorted((r for r in results if r[0] == kind), key=lambda r: (r[2] != "ok", r[3]))
        names = "omega, zeta, kf, ki" if kind == "raibert-craig" else "omega, zeta, k"
        print(f"{kind} ({names}): force err RMS [N], pos err RMS [mm]")
        for _, params, status, fe, pe in rows:
            print(f"  {params}: {status} {fe:.3g} {pe:.3g}")


if __name__ == "__main__":
    main()
