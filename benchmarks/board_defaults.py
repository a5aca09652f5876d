"""The measurements behind hybridnn's defaults for the board: the stiffness error, model errors.

``python benchmarks/board_defaults.py`` prints two Markdown tables of ``docs/board.md``:

- the controller told 0.1x to 10x the stiffness on 1e3, 1e4 and 1e5 N/m tables, with the
  stiffness estimate (the default) and without it;
- the model-error cells: a model 0.76 kg heavier than the arm (the hand twice), from rest,
  from 5 cm and without the touch cap; the arm carrying 0.76 kg the model lacks; a nominal
  model 30 % light without the network; 1 N m of joint Coulomb friction; each with the force
  integral (the default) and without it (``force_integral = "none"``).

Every run is ``examples/panda_table_circle.toml`` (1 kHz, the known model unless said) with
the ``--set`` values printed in its row, 2 s (4 s for the friction), on a process pool.
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
PANDA = ROOT / "examples" / "panda_table_circle.toml"
SCALES = (0.1, 0.3, 1.0, 3.0, 10.0)
STIFFNESSES = ("1e3", "1e4", "1e5")
HEAVY = ["controller.compensator='nominal'", "controller.link_scales={panda_hand=2.0411}"]
#: The model-error cells: name -> (--set values, duration [s]).
MODEL_CELLS: dict[str, tuple[list[str], float]] = {
    "model 0.76 kg heavy, from rest": (HEAVY, 2.0),
    "model 0.76 kg heavy, from 5 cm": ([*HEAVY, "faults.start_offset=0.05", "settle=1.5"], 2.0),
    "model 0.76 kg heavy, no touch cap": ([*HEAVY, "controller.touch_speed='none'"], 2.0),
    "arm carrying 0.76 kg the model lacks": (["faults.payload_mass=0.76"], 2.0),
    "nominal 30 % light, no network": (
        ["controller.compensator='nominal'", "controller.mass_scale=0.7"],
        2.0,
    ),
    "joint Coulomb 1 N m, nominal-nn": (
        ["controller.compensator='nominal-nn'", "joints.friction=1.0", "settle=2.0"],
        4.0,
    ),
    "joint Coulomb 1 N m, known": (["joints.friction=1.0", "settle=2.0"], 4.0),
}


def run(sets: list[str], duration: float) -> dict[str, Any]:
    """One run's metrics (and its last force) for ``--set`` values."""
    import logging

    from hybridnn.scenarios.build import load_scenario, run_scenario
    from hybridnn.simulation.metrics import compute_metrics

    logging.getLogger("hybridnn").setLevel(logging.ERROR)
    traj = run_scenario(load_scenario(PANDA, sets), duration=duration)
    return {**compute_metrics(traj), "force_end": float(traj.force[-1, 0])}


def _cell(m: dict[str, Any]) -> str:
    settle = m["settle_time"]
    when = "never" if settle is None else f"{settle:.2f} s"
    rms = "-" if m["status"] == "failed" else f"{m['force_error_rms']:.2g} N"
    return f"{m['status']}, {rms}, peak {m['force_peak_ratio']:.2f} Fd, 1 % at {when}"


def main() -> int:
    """Run both tables on two workers and print them."""
    stiff = [(k, s, est) for k in STIFFNESSES for s in SCALES for est in ("auto", "false")]
    jobs = [
        (
            [
                f"surface.stiffness={k}",
                f"controller.stiffness_scale={s}",
                f"controller.stiffness_estimate={est if est == 'false' else repr(est)}",
                "settle=1.0",
            ],
            2.0,
        )
        for k, s, est in stiff
    ]
    names = list(MODEL_CELLS)
    for name in names:
        sets, duration = MODEL_CELLS[name]
        jobs.append((sets, duration))
        jobs.append(([*sets, "controller.force_integral='none'"], duration))
    with ProcessPoolExecutor(2) as pool:
        results = list(pool.map(run, *zip(*jobs, strict=True)))
    print("| k [N/m] | told | with the estimate (default) | without it |")
    print("|---|---|---|---|")
    for i in range(0, len(stiff), 2):
        k, s, _ = stiff[i]
        print(f"| {k} | {s:g} x | {_cell(results[i])} | {_cell(results[i + 1])} |")
    print()
    print("| cell (`--set`) | with the force integral (default) | without it |")
    print("|---|---|---|")
    base = len(stiff)
    for j, name in enumerate(names):
        on, off = results[base + 2 * j], results[base + 2 * j + 1]
        sets = " ".join(f"`{v}`" for v in MODEL_CELLS[name][0])
        print(
            f"| {name} ({sets}) | {_cell(on)}, F end {on['force_end']:.3f} N | "
            f"{_cell(off)}, F end {off['force_end']:.3f} N |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
