"""hybridnn benchmarks: the control step against the Pinocchio floor, the plant, the loop.

Measures, in one run, on the two-link arm, ur5 and panda:

- the floor: the Pinocchio calls one control step cannot avoid for one state
  (M, C, G, frame Jacobian and its time variation, tool pose), timed as one batch;
- the controller update for each compensator and its ratio to the floor;
- the plant step (forward dynamics + contact, one RK4 step = 4 evaluations);
- the closed-loop real-time factor at a 1 kHz control rate (sampled mode, 1 ms RK4)
  and in the paper's continuous mode;
- the whole paper reproduction (``hybridnn reproduce``) wall time;
- per-step cost against the number of joints (planar chains of 2 to 30 links), as a PNG;
- sweep throughput (short paper runs) with 1 and 2 worker processes.

Every time is the median of several repetitions, with the interquartile range.
Run: ``python benchmarks/run.py [--quick] [--out DIR]``; it prints a table and writes
``DIR/benchmarks.json`` and ``DIR/cost_vs_dof.png``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pinocchio as pin

from hybridnn import RobotModel, perturbed, planar_chain, two_link_planar
from hybridnn.control.hybrid import HybridController
from hybridnn.control.references import Hold, constant
from hybridnn.model.surface import PlaneSurface
from hybridnn.scenarios.paper import run_case
from hybridnn.simulation.loop import simulate
from hybridnn.simulation.plant import PinocchioPlant


def timeit(fn: Callable[[], object], repeat: int = 15, min_time: float = 0.05) -> dict[str, float]:
    """Median and interquartile range of one call [us], from batches of calls."""
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        if time.perf_counter() - t0 > min_time / 5:
            break
        n *= 2
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        samples.append((time.perf_counter() - t0) / n * 1e6)
    q1, med, q3 = np.percentile(samples, [25, 50, 75])
    return {"median_us": float(med), "iqr_us": float(q3 - q1)}


def arms() -> dict[str, tuple[RobotModel, PlaneSurface, np.ndarray]]:
    """The benchmark arms, a surface each, and a configuration in contact."""
    out = {}
    two = two_link_planar()
    q = np.array([-0.787, 1.574])
    out["two_link"] = (two, PlaneSurface([0.609, 0.0], [1.0, 0.0], 1e4), q)
    ur5 = RobotModel.from_example_robot_data("ur5", "tool0", "pose")
    q = np.array([-0.4, -1.5, 1.8, -2.1, -1.4, 1.1])
    p = ur5.kinematics(q)[0]
    out["ur5"] = (ur5, PlaneSurface(p - [0, 0, -0.001], [0, 0, -1.0], 1e4), q)
    panda = RobotModel.from_example_robot_data(
        "panda",
        "panda_hand_tcp",
        "pose",
        locked_joints=["panda_finger_joint1", "panda_finger_joint2"],
    )
    q = panda.reference_configuration
    p = panda.kinematics(q)[0]
    out["panda"] = (panda, PlaneSurface(p - [0, 0, -0.001], [0, 0, -1.0], 1e4), q)
    return out


def floor_call(robot: RobotModel, q: np.ndarray, v: np.ndarray) -> Callable[[], object]:
    """The unavoidable Pinocchio calls of one control step, as one batch."""
    model, data, fid, ref = (
        robot.model,
        robot.model.createData(),
        robot.frame_id,
        pin.LOCAL_WORLD_ALIGNED,
    )

    def call() -> None:
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacement(model, data, fid)
        pin.getFrameJacobian(model, data, fid, ref)
        pin.getFrameJacobianTimeVariation(model, data, fid, ref)
        pin.crba(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, v)
        pin.computeGeneralizedGravity(model, data, q)

    return call


def controller(
    robot: RobotModel, surface: PlaneSurface, q: np.ndarray, comp: str
) -> HybridController:
    rot = robot.kinematics(q)[1] if robot.task == "pose" else None
    x0 = robot.kinematics(q)[0][: 2 if robot.task == "planar" else 3]
    nominal = perturbed(robot, 0.7) if comp in ("nominal", "nominal-nn") else None
    # The library's defaults: Kd = k M(q0), lambda = k, the network derived, a soft start.
    return HybridController(
        robot.copy(),
        surface,
        constant(10.0),
        Hold(x0),
        compensator=comp,  # type: ignore[arg-type]
        nominal=nominal,
        orientation=rot,
        rest_posture=q,
    )


def rtf(
    robot: RobotModel, surface: PlaneSurface, q: np.ndarray, mode: str, seconds: float
) -> float:
    ctrl = controller(robot, surface, q, "nominal-nn")
    t0 = time.perf_counter()
    traj = simulate(PinocchioPlant(robot, surface), ctrl, seconds, q, dt=1e-3, mode=mode)  # type: ignore[arg-type]
    wall = time.perf_counter() - t0
    if traj.meta["status"] != "ok":
        raise RuntimeError(f"benchmark run failed: {traj.meta['reason']}")
    return seconds / wall


def _short_run(i: int) -> float:
    traj = run_case("nn", duration=0.5, mode="sampled")
    return float(traj.force[-1, 0]) + 0 * i


def sweep_throughput(workers: int, runs: int) -> float:
    t0 = time.perf_counter()
    if workers == 1:
        for i in range(runs):
            _short_run(i)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            list(pool.map(_short_run, range(runs)))
    return runs / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the reproduction, fewer runs")
    parser.add_argument("--out", default="out/benchmarks", help="output folder")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result: dict[str, object] = {
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.processor() or ''}",
        "python": platform.python_version(),
        "pinocchio": pin.__version__,
        "numpy": np.__version__,
    }
    rng = np.random.default_rng(0)
    per_arm: dict[str, dict[str, object]] = {}
    for name, (robot, surface, q) in arms().items():
        v = rng.uniform(-0.5, 0.5, robot.nv)
        F = np.array([surface.force(robot.kinematics(q)[0]) or 5.0])
        row: dict[str, object] = {"nv": robot.nv, "m": robot.m}
        floor = timeit(floor_call(robot, q, v))
        row["floor"] = floor
        for comp in ("known", "nominal", "nn", "nominal-nn"):
            ctrl = controller(robot, surface, q, comp)
            t = timeit(lambda c=ctrl, q=q, v=v, F=F: c.update(0.1, q, v, F))
            t["ratio_to_floor"] = t["median_us"] / floor["median_us"]
            row[f"update_{comp}"] = t
        plant = PinocchioPlant(robot, surface)
        tau = np.zeros(robot.nv)
        row["plant_rk4_step"] = timeit(
            lambda p=plant, q=q, v=v, tau=tau: p.step(q, v, tau, 0.0, 1e-3)
        )
        seconds = 0.5 if args.quick else 2.0
        row["rtf_sampled_1kHz"] = rtf(robot, surface, q, "sampled", seconds)
        row["rtf_continuous_1ms"] = rtf(robot, surface, q, "continuous", seconds)
        per_arm[name] = row
        print(
            f"{name}: floor {floor['median_us']:.1f} us, update nn "
            f"{row['update_nn']['median_us']:.1f} us",
            flush=True,
        )  # type: ignore[index]
    result["arms"] = per_arm

    dofs = [2, 3, 5, 8, 12, 16, 20, 25, 30]
    cost = []
    for n in dofs:
        robot = planar_chain(n)
        q = np.full(n, 0.3)
        q[0] = -0.5
        p = robot.kinematics(q)[0]
        surface = PlaneSurface(p[:2] - [0.001, 0.0], [1.0, 0.0], 1e4)
        ctrl = controller(robot, surface, q, "nn")
        v = np.zeros(n)
        upd = timeit(lambda c=ctrl, q=q, v=v: c.update(0.1, q, v, [10.0]), repeat=15)
        plant = PinocchioPlant(robot, surface)
        step = timeit(
            lambda p=plant, q=q, v=v: p.step(q, v, np.zeros(len(q)), 0.0, 1e-3), repeat=15
        )
        cost.append({"n": n, "update_us": upd["median_us"], "plant_rk4_us": step["median_us"]})
    result["cost_vs_dof"] = cost
    _plot_cost(cost, out / "cost_vs_dof.png")

    runs = 6 if args.quick else 16
    one = sweep_throughput(1, runs)
    two = sweep_throughput(2, runs)
    result["sweep"] = {"runs": runs, "runs_per_s_1": one, "runs_per_s_2": two, "speedup": two / one}

    if not args.quick:
        from hybridnn.studies.reproduce import reproduce

        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            reproduce(tmp, progress=False)
            result["reproduction_wall_s"] = time.perf_counter() - t0
    (out / "benchmarks.json").write_text(json.dumps(result, indent=2) + "\n")
    print(table(result))


def _plot_cost(cost: list[dict[str, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = [c["n"] for c in cost]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    ax.plot(n, [c["update_us"] for c in cost], "o-", label="controller update (nn)")
    ax.plot(n, [c["plant_rk4_us"] for c in cost], "s-", label="plant RK4 step (4 ABA)")
    ax.set_xlabel("number of joints n (planar chain)")
    ax.set_ylabel("time per call [us]")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.4)
    ax.legend()
    ax.set_title("Cost against degrees of freedom")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(result: dict) -> str:
    lines = [
        f"machine: {result['machine']}; Python {result['python']}, Pinocchio "
        f"{result['pinocchio']}, NumPy {result['numpy']}",
        "",
        "| arm | n | floor [us] | update known [us] (x floor) | update nominal-nn [us] (x floor) "
        "| update nn [us] (x floor) | plant RK4 step [us] | RTF 1 kHz sampled | RTF continuous |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in result["arms"].items():

        def u(key: str, r: dict = r) -> str:
            t = r[key]
            return f"{t['median_us']:.0f} +- {t['iqr_us']:.0f} ({t['ratio_to_floor']:.1f}x)"

        lines.append(
            f"| {name} | {r['nv']} | {r['floor']['median_us']:.1f} +- {r['floor']['iqr_us']:.1f} | "
            f"{u('update_known')} | {u('update_nominal-nn')} | {u('update_nn')} | "
            f"{r['plant_rk4_step']['median_us']:.0f} | {r['rtf_sampled_1kHz']:.1f}x | "
            f"{r['rtf_continuous_1ms']:.1f}x |"
        )
    s = result["sweep"]
    lines.append("")
    lines.append(
        f"sweep ({s['runs']} runs of 0.5 s): {s['runs_per_s_1']:.2f} runs/s with 1 process, "
        f"{s['runs_per_s_2']:.2f} with 2 ({s['speedup']:.2f}x)"
    )
    if "reproduction_wall_s" in result:
        lines.append(
            f"paper reproduction (6 cases, figures): {result['reproduction_wall_s']:.1f} s"
        )
    c = result["cost_vs_dof"]
    lines.append(
        "cost vs n (update nn / plant RK4, us): "
        + ", ".join(f"n={x['n']}: {x['update_us']:.0f}/{x['plant_rk4_us']:.0f}" for x in c)
    )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
