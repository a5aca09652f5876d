"""hybridnn benchmarks: each timed step against the Pinocchio calls it needs (the floor).

Measures, in one run, on the two-link arm, ur5, panda and a 30-joint planar chain:

- the controller update (``HybridController.update``, each compensator) against its
  floor: the Pinocchio calls one update makes (the task Jacobian and its rate with the
  tool pose; two RNEA passes for a compensator with a model), timed as one batch;
- the plant's RK4 step (4 stages of contact and forward dynamics) against its floor
  (4 x frame Jacobian, tool pose and ABA);
- the closed-loop real-time factor at a 1 kHz control rate (sampled mode, 1 ms RK4) and
  in the paper's continuous mode (the controller in each RK4 stage), beside the real-time
  factor of the floors alone (the controller's floor once or four times per step, plus
  the plant's);
- the paper reproduction (``hybridnn reproduce``, six cases with figures) wall time;
- the kernels' first-call compile time (an empty numba cache) and the cached load;
- per-step cost against the number of joints (planar chains of 2 to 30 links), as a PNG;
- sweep throughput (short paper runs) with 1 and 2 worker processes.

Every time is the median of several repetitions, with the interquartile range. The step runs
as the library runs it: in the compiled C++ core where it is built (``hybridnn compile
--core``), else the Python path (``HYBRIDNN_CORE=0`` forces it; ``benchmarks/core.py``
measures both in one run).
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

from hybridnn import RobotModel, core, perturbed, planar_chain, two_link_planar
from hybridnn.control.hybrid import COMPENSATORS, HybridController
from hybridnn.control.references import Hold, constant
from hybridnn.model.surface import PlaneSurface
from hybridnn.scenarios.paper import run_case
from hybridnn.simulation.loop import simulate
from hybridnn.simulation.plant import PinocchioPlant


def _numba_version() -> str:
    try:
        import numba
    except ImportError:
        return "not installed"
    return str(numba.__version__)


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
    out["chain30"] = _chain(30)
    return out


def _chain(n: int) -> tuple[RobotModel, PlaneSurface, np.ndarray]:
    """A planar chain of ``n`` links, a wall just touched at a bent posture."""
    robot = planar_chain(n)
    q = np.full(n, 0.3)
    q[0] = -0.5
    p = robot.kinematics(q)[0]
    return robot, PlaneSurface(p[:2] - [0.001, 0.0], [1.0, 0.0], 1e4), q


def floor_call(robot: RobotModel, q: np.ndarray, v: np.ndarray, comp: str) -> Callable[[], object]:
    """The Pinocchio calls of one controller update, as one batch.

    The task Jacobian, its time variation and the tool pose (one kinematic pass); for a
    compensator with a model (known, nominal) two RNEA passes for ``M qr'' + C qr' + G``.
    """
    model, data, fid, ref = (
        robot.model,
        robot.model.createData(),
        robot.frame_id,
        pin.LOCAL_WORLD_ALIGNED,
    )
    model_h = comp != "nn"
    no_g = robot.model.copy()
    no_g.gravity.setZero()
    data_no_g = no_g.createData()

    def call() -> None:
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacement(model, data, fid)
        pin.getFrameJacobian(model, data, fid, ref)
        pin.getFrameJacobianTimeVariation(model, data, fid, ref)
        if model_h:
            pin.rnea(model, data, q, v, v)
            pin.rnea(no_g, data_no_g, q, v, v)

    return call


def plant_floor_call(robot: RobotModel, q: np.ndarray, v: np.ndarray) -> Callable[[], object]:
    """The Pinocchio calls of one RK4 plant step: 4 x (frame Jacobian, tool pose, ABA)."""
    model, data, fid, ref = (
        robot.model,
        robot.model.createData(),
        robot.frame_id,
        pin.LOCAL_WORLD_ALIGNED,
    )
    tau = np.zeros(robot.nv)

    def call() -> None:
        for _ in range(4):
            pin.computeFrameJacobian(model, data, q, fid, ref)
            pin.updateFramePlacement(model, data, fid)
            pin.aba(model, data, q, v, tau)

    return call


def controller(
    robot: RobotModel, surface: PlaneSurface, q: np.ndarray, comp: str, posture_gain: float = 0.0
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
        posture_gain=posture_gain,
    )


def rtf(
    robot: RobotModel, surface: PlaneSurface, q: np.ndarray, mode: str, seconds: float
) -> float:
    # The 30-link chain's 28-dimensional null space needs a posture: without one the
    # network's run leaves the speed limit within a second (a limit of the defaults).
    ctrl = controller(robot, surface, q, "nominal-nn", 20.0 if robot.nv > 7 else 0.0)
    plant = PinocchioPlant(robot, surface)
    simulate(plant, ctrl, 0.01, q, dt=1e-3, mode=mode)  # type: ignore[arg-type]  # warm up
    t0 = time.perf_counter()
    traj = simulate(plant, ctrl, seconds, q, dt=1e-3, mode=mode)  # type: ignore[arg-type]
    wall = time.perf_counter() - t0
    if traj.meta["status"] != "ok":
        raise RuntimeError(f"benchmark run failed: {traj.meta['reason']}")
    return seconds / wall


_COMPILE = """
import time
t0 = time.perf_counter()
from hybridnn.scenarios.paper import run_case
for mode in ("continuous", "sampled"):
    for case in ("known", "nominal-nn"):
        run_case(case, duration=0.01, mode=mode)
print(time.perf_counter() - t0)
"""


def compile_times() -> dict[str, float]:
    """Import and two short runs of each mode: empty numba cache, then cached, then pure."""
    import subprocess
    import sys

    def run(env: dict[str, str]) -> float:
        done = subprocess.run(
            [sys.executable, "-c", _COMPILE], env={**os.environ, **env}, check=True,
            capture_output=True, text=True,
        )  # fmt: skip
        return float(done.stdout.split()[-1])

    with tempfile.TemporaryDirectory() as cache:
        cold = run({"NUMBA_CACHE_DIR": cache})
        warm = run({"NUMBA_CACHE_DIR": cache})
    return {"cold_s": cold, "cached_s": warm, "pure_s": run({"HYBRIDNN_JIT": "0"})}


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
        "numba": _numba_version(),
        "core": "built" if core.load() is not None else "not built",
    }
    rng = np.random.default_rng(0)
    per_arm: dict[str, dict[str, object]] = {}
    for name, (robot, surface, q) in arms().items():
        v = rng.uniform(-0.5, 0.5, robot.nv)
        F = np.array([surface.force(robot.kinematics(q)[0]) or 5.0])
        row: dict[str, object] = {"nv": robot.nv, "m": robot.m}
        for comp in COMPENSATORS:
            floor = timeit(floor_call(robot, q, v, comp))["median_us"]
            ctrl = controller(robot, surface, q, comp)
            t = timeit(lambda c=ctrl, q=q, v=v, F=F: c.update(0.1, q, v, F))
            t.update(floor_us=floor, ratio_to_floor=t["median_us"] / floor)
            row[f"update_{comp}"] = t
        plant = PinocchioPlant(robot, surface)
        tau = np.zeros(robot.nv)
        step = timeit(lambda p=plant, q=q, v=v, tau=tau: p.step(q, v, tau, 0.0, 1e-3))
        step["floor_us"] = timeit(plant_floor_call(robot, q, v))["median_us"]
        step["ratio_to_floor"] = step["median_us"] / step["floor_us"]
        row["plant_rk4_step"] = step
        seconds = 0.5 if args.quick else 2.0
        ctrl_floor = row["update_nominal-nn"]["floor_us"]  # type: ignore[index]
        for mode, calls in (("sampled", 1), ("continuous", 4)):
            got = rtf(robot, surface, q, mode, seconds)
            floor_rtf = 1e3 / (calls * ctrl_floor + step["floor_us"])
            row[f"rtf_{mode}"] = {"rtf": got, "floor_rtf": floor_rtf, "fraction": got / floor_rtf}
        per_arm[name] = row
        print(
            f"{name}: update nn {row['update_nn']['median_us']:.1f} us "  # type: ignore[index]
            f"({row['update_nn']['ratio_to_floor']:.1f}x floor), RTF sampled "  # type: ignore[index]
            f"{row['rtf_sampled']['rtf']:.1f}x",  # type: ignore[index]
            flush=True,
        )
    result["arms"] = per_arm

    cost = []
    for n in [2, 3, 5, 8, 12, 16, 20, 25, 30]:
        robot, surface, q = _chain(n)
        ctrl = controller(robot, surface, q, "nn")
        v = np.zeros(n)
        upd = timeit(lambda c=ctrl, q=q, v=v: c.update(0.1, q, v, [10.0]), repeat=9)
        plant = PinocchioPlant(robot, surface)
        tau = np.zeros(n)
        step = timeit(lambda p=plant, q=q, v=v, tau=tau: p.step(q, v, tau, 0.0, 1e-3), repeat=9)
        cost.append(
            {
                "n": n,
                "update_us": upd["median_us"],
                "update_floor_us": timeit(floor_call(robot, q, v, "nn"), repeat=9)["median_us"],
                "plant_rk4_us": step["median_us"],
                "plant_floor_us": timeit(plant_floor_call(robot, q, v), repeat=9)["median_us"],
            }
        )
    result["cost_vs_dof"] = cost
    _plot_cost(cost, out / "cost_vs_dof.png")
    result["compile"] = compile_times()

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
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.plot(n, [c["update_us"] for c in cost], "o-", color="C0", label="controller update (nn)")
    ax.plot(n, [c["update_floor_us"] for c in cost], "o--", color="C0", alpha=0.6,
            label="its Pinocchio floor")  # fmt: skip
    ax.plot(n, [c["plant_rk4_us"] for c in cost], "s-", color="C1", label="plant RK4 step")
    ax.plot(n, [c["plant_floor_us"] for c in cost], "s--", color="C1", alpha=0.6,
            label="its Pinocchio floor (4 x Jacobian + ABA)")  # fmt: skip
    ax.set_xlabel("number of joints n (planar chain)")
    ax.set_ylabel("time per call [us]")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize=9)
    ax.set_title("Cost against degrees of freedom (solid) and the Pinocchio floor (dashed)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: How the README's speed table names the arms.
README_ARMS = {
    "two_link": "paper's two-link",
    "ur5": "ur5",
    "panda": "panda",
    "chain30": "30-link planar chain",
}


def readme_table(result: dict) -> str:
    """The README's speed table (a test keeps the README equal to it)."""
    lines = [
        "| arm | update, network [us] (x floor) | update, nominal + network [us] (x floor) "
        "| plant RK4 step [us] | real time, 1 kHz sampled | real time, continuous |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in result["arms"].items():
        nn, both = r["update_nn"], r["update_nominal-nn"]
        label = README_ARMS.get(name, name)
        lines.append(
            f"| {label} | {nn['median_us']:.0f} ({nn['ratio_to_floor']:.1f}x) "
            f"| {both['median_us']:.0f} ({both['ratio_to_floor']:.1f}x) "
            f"| {r['plant_rk4_step']['median_us']:.0f} | {r['rtf_sampled']['rtf']:.1f}x "
            f"| {r['rtf_continuous']['rtf']:.1f}x |"
        )
    return "\n".join(lines) + "\n"


def table(result: dict) -> str:
    lines = [
        f"machine: {result['machine']}; Python {result['python']}, Pinocchio "
        f"{result['pinocchio']}, NumPy {result['numpy']}, numba {result.get('numba', '-')}, "
        f"compiled core {result.get('core', 'not built')}",
        "",
        "Controller update [us] and its ratio to the Pinocchio calls it makes (the floor):",
        "",
        "| arm | n | " + " | ".join(COMPENSATORS) + " |",
        "|---|---|" + "---|" * len(COMPENSATORS),
    ]
    for name, r in result["arms"].items():
        cells = []
        for comp in COMPENSATORS:
            t = r[f"update_{comp}"]
            cells.append(
                f"{t['median_us']:.1f} +- {t['iqr_us']:.1f} ({t['ratio_to_floor']:.1f}x of "
                f"{t['floor_us']:.1f})"
            )
        lines.append(f"| {name} | {r['nv']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Plant RK4 step and the closed loop (nominal-nn), real-time factor against the floors':",
        "",
        "| arm | plant RK4 step [us] (x floor) | RTF 1 kHz sampled (floor's, fraction) "
        "| RTF continuous (floor's, fraction) |",
        "|---|---|---|---|",
    ]
    for name, r in result["arms"].items():
        p, s, c = r["plant_rk4_step"], r["rtf_sampled"], r["rtf_continuous"]
        lines.append(
            f"| {name} | {p['median_us']:.0f} ({p['ratio_to_floor']:.1f}x of {p['floor_us']:.1f}) "
            f"| {s['rtf']:.1f}x ({s['floor_rtf']:.0f}x, {100 * s['fraction']:.0f} %) "
            f"| {c['rtf']:.1f}x ({c['floor_rtf']:.0f}x, {100 * c['fraction']:.0f} %) |"
        )
    sw = result["sweep"]
    lines.append("")
    lines.append(
        f"sweep ({sw['runs']} runs of 0.5 s): {sw['runs_per_s_1']:.2f} runs/s with 1 process, "
        f"{sw['runs_per_s_2']:.2f} with 2 ({sw['speedup']:.2f}x)"
    )
    if "reproduction_wall_s" in result:
        lines.append(
            f"paper reproduction (6 cases, figures): {result['reproduction_wall_s']:.1f} s"
        )
    cp = result["compile"]
    lines.append(
        f"import + 4 short runs: {cp['cold_s']:.1f} s with an empty numba cache (compiling), "
        f"{cp['cached_s']:.1f} s cached, {cp['pure_s']:.1f} s with HYBRIDNN_JIT=0"
    )
    c = result["cost_vs_dof"]
    lines.append(
        "cost vs n (update nn / its floor / plant RK4 / its floor, us): "
        + ", ".join(
            f"n={x['n']}: {x['update_us']:.0f}/{x['update_floor_us']:.0f}/"
            f"{x['plant_rk4_us']:.0f}/{x['plant_floor_us']:.0f}"
            for x in c
        )
    )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
