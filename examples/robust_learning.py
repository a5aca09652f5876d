"""The paper's tuning law against robust options, from 1 cm off the wall (network alone).

The two-link arm starts 1 cm off the wall at rest; the network alone (zero initial
weights, 5 hidden units) must learn the whole robot function through the impact. Each
variant runs the paper's 15 s; the table gives the force error RMS over [5, 15] s, its
maximum there, the number of bursts (times the error rises back above 0.1 N after
t = 5 s) and the output-weight norm at 5, 10 and 15 s. Writes
``out/robust_learning/robust_learning.png`` and ``table.md``.
Run: ``python examples/robust_learning.py [--mode sampled] [--out DIR]``.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hybridnn.control.network import Network  # noqa: E402
from hybridnn.files import atomic_write_text  # noqa: E402
from hybridnn.scenarios.paper import run_case  # noqa: E402
from hybridnn.simulation.metrics import force_error  # noqa: E402

VARIANTS: dict[str, dict] = {
    "paper law (Eq. 38)": {},
    "e-modification, kappa = 0.003": {"law": "e", "kappa": 0.003},
    "sigma-modification, kappa = 0.01": {"law": "sigma", "kappa": 0.01},
    "norm bound: W, V inside a ball of 120": {"max_norm": 120.0},
    "random initial V (std 0.1, seed 0)": {"init_scale": 0.1},
    "paper law, Gv = 1 (slower input layer)": {"Gv": 1.0},
}
THRESHOLD = 0.1  # [N] a burst is the error rising back above this after t = 5 s


def _run(item: tuple[str, dict, str, float]) -> tuple[str, dict]:
    name, kw, mode, duration = item
    traj = run_case(
        "nn", start_offset=0.01, mode=mode, duration=duration, network=Network(7, 2, **kw)
    )
    err = force_error(traj)
    start = min(5.0, duration / 3)
    late = traj.t >= start
    above = err[late] > THRESHOLD
    bursts = int(np.sum(above[1:] & ~above[:-1]))
    w = traj.diagnostics["weight_norm_W"]

    def at(t: float) -> float:
        return float(w[min(np.searchsorted(traj.t, t), len(w) - 1)])

    return name, {
        "status": traj.meta["status"],
        "rms": float(np.sqrt(np.mean(err[late] ** 2))),
        "max": float(err[late].max()),
        "bursts": bursts,
        "w": (at(duration / 3), at(2 * duration / 3), at(duration)),
        "t": traj.t,
        "err": err,
        "wn": w,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mode", choices=["continuous", "sampled"], default="continuous")
    parser.add_argument("--out", default="out/robust_learning")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--duration", type=float, default=15.0, help="simulated time [s]")
    args = parser.parse_args()
    items = [(name, kw, args.mode, args.duration) for name, kw in VARIANTS.items()]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = dict(pool.map(_run, items))
    lines = [
        f"From 1 cm off the wall, network alone, {args.mode} mode, dt = 1 ms, "
        f"{args.duration:g} s (RMS from t = {min(5.0, args.duration / 3):g} s; weights at "
        "a third, two thirds and the end):",
        "",
        "| tuning | force err RMS [N] | max [N] | bursts | norm of W at T/3, 2T/3, T |",
        "|---|---|---|---|---|",
    ]
    for name, r in results.items():
        w = " / ".join(f"{x:.1f}" for x in r["w"])
        lines.append(f"| {name} | {r['rms']:.3g} | {r['max']:.3g} | {r['bursts']} | {w} |")
    table = "\n".join(lines) + "\n"
    print(table)
    out = Path(args.out)
    atomic_write_text(out / "table.md", table)
    fig, (a, b) = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    for i, (name, r) in enumerate(results.items()):
        a.semilogy(r["t"], np.maximum(r["err"], 1e-12), color=f"C{i}", lw=1.1, label=name)
        b.plot(r["t"], r["wn"], color=f"C{i}", lw=1.3)
    a.axhline(THRESHOLD, color="k", ls=":", lw=0.8)
    a.set_ylabel("|F - Fd| [N]")
    a.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    a.grid(True, alpha=0.4)
    b.set_ylabel("|W| (output weights)")
    b.set_xlabel("time [s]")
    b.grid(True, alpha=0.4)
    a.set_title(f"Robust learning from 1 cm off the wall ({args.mode})")
    fig.tight_layout()
    fig.savefig(out / "robust_learning.png", dpi=110)
    print(f"wrote {out / 'robust_learning.png'}")


if __name__ == "__main__":
    main()
