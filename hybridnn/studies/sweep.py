"""Monte-Carlo robustness sweeps: N seeded perturbed copies of a scenario.

Each run draws, from its seed, a nominal-model mass scale in ``[1 - mass, 1 + mass]``,
a controller stiffness scale log-uniform in ``[1 / stiffness, stiffness]``, force
sensor noise of standard deviation ``noise`` (seeded per run) and a start offset off
the surface uniform in ``[0, start]``. Runs go to any ``concurrent.futures.Executor``
(a process pool by default; a Dask ``distributed`` client's ``get_executor()`` works
the same). Each result is appended to ``runs.jsonl`` as soon as it finishes, so an
interrupted sweep keeps what it has and resumes where it stopped.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hybridnn.exceptions import ConfigurationError, HybridNNError
from hybridnn.files import atomic_write_text
from hybridnn.simulation.metrics import compute_metrics


@dataclass(frozen=True)
class Perturbation:
    """Ranges of the perturbations (all zero or one: no perturbation).

    Attributes:
        mass: Half-width of the nominal model's mass scale around 1 (0.3: +-30 %).
        stiffness: Largest factor of the controller's stiffness error (2: 1/2 to 2).
        noise: Standard deviation of the force sensor noise [N].
        start: Largest start offset off the surface [m].
    """

    mass: float = 0.0
    stiffness: float = 1.0
    noise: float = 0.0
    start: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.mass < 1.0:
            raise ConfigurationError(f"perturbation mass must be in [0, 1), got {self.mass}")
        if self.stiffness < 1.0:
            raise ConfigurationError(f"perturbation stiffness must be >= 1, got {self.stiffness}")
        if self.noise < 0.0 or self.start < 0.0:
            raise ConfigurationError("perturbation noise and start must be >= 0")

    @classmethod
    def parse(cls, text: str) -> Perturbation:
        """``"mass=0.3,stiffness=2,noise=0.5,start=0.005"`` (any subset).

        Raises:
            ConfigurationError: for an unknown name or a value that is not a number.
        """
        values: dict[str, float] = {}
        for item in filter(None, (p.strip() for p in text.split(","))):
            name, sep, raw = item.partition("=")
            if not sep or name not in cls.__dataclass_fields__:
                raise ConfigurationError(
                    f"--perturb item {item!r}: expected NAME=VALUE with NAME one of "
                    f"{', '.join(cls.__dataclass_fields__)}"
                )
            try:
                values[name] = float(raw)
            except ValueError as exc:
                raise ConfigurationError(f"--perturb {name}={raw!r}: not a number") from exc
        return cls(**values)

    def draw(self, seed: int) -> dict[str, float]:
        """The perturbed values of run ``seed``."""
        rng = np.random.default_rng(seed)
        return {
            "mass_scale": float(1.0 + rng.uniform(-self.mass, self.mass)),
            "stiffness_scale": float(math.exp(rng.uniform(-1, 1) * math.log(self.stiffness))),
            "force_noise": self.noise,
            "start_offset": float(rng.uniform(0.0, self.start)),
        }


def run_one(
    scenario: str, seed: int, values: dict[str, float], overrides: list[str], duration: float | None
) -> dict[str, Any]:
    """Run one perturbed copy; never raises (a failure is a result with its reason)."""
    from hybridnn.scenarios.build import load_scenario, run_scenario

    sets = [
        *overrides,
        f"controller.mass_scale={values['mass_scale']!r}",
        f"controller.stiffness_scale={values['stiffness_scale']!r}",
        f"faults.force_noise={values['force_noise']!r}",
        f"faults.seed={seed}",
        f"faults.start_offset={values['start_offset']!r}",
    ]
    row: dict[str, Any] = {"seed": seed, **values}
    try:
        sc = load_scenario(scenario, sets)
        traj = run_scenario(sc, duration=duration)
        metrics = compute_metrics(traj, window_start=sc[""]["settle"])
        metrics["force_desired_mean"] = float(np.mean(np.abs(traj.force_desired)))
    except HybridNNError as exc:
        metrics = {"status": "failed", "reason": f"{type(exc).__name__}: {exc}"}
    row.update(metrics)
    return row


def _read_rows(path: Path) -> list[dict[str, Any]]:
    rows = []
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                continue  # a line cut by an interruption: that run is redone
    return rows


def summarize(rows: Iterable[dict[str, Any]], tolerance: float = 0.01) -> dict[str, Any]:
    """Fractions bounded and within tolerance, and error percentiles.

    A run is *bounded* when it finished without leaving its safety limits, and *within
    tolerance* when its force error RMS is at most ``tolerance`` times the mean desired
    force.
    """
    rows = list(rows)
    n = len(rows)
    ok = [r for r in rows if r.get("status") == "ok"]
    within = [
        r
        for r in ok
        if r["force_error_rms"] <= tolerance * max(r.get("force_desired_mean", 0), 1e-12)
    ]

    def pct(key: str) -> dict[str, float]:
        vals = np.array([r[key] for r in ok if r.get(key) is not None], dtype=float)
        if not vals.size:
            return {}
        qs = np.percentile(vals, [0, 50, 90, 99, 100])
        return dict(zip(["min", "p50", "p90", "p99", "max"], map(float, qs), strict=True))

    return {
        "runs": n,
        "bounded": len(ok),
        "bounded_fraction": len(ok) / n if n else float("nan"),
        "within_tolerance": len(within),
        "within_fraction": len(within) / n if n else float("nan"),
        "tolerance": tolerance,
        "force_error_rms": pct("force_error_rms"),
        "position_error_rms": pct("position_error_rms"),
        "torque_peak": pct("torque_peak"),
        "failures": [
            {"seed": r["seed"], "reason": r.get("reason", "")}
            for r in rows
            if r.get("status") != "ok"
        ],
    }


def summary_markdown(summary: dict[str, Any]) -> str:
    """The sweep table."""
    s = summary
    lines = [
        f"runs: {s['runs']}; bounded: {s['bounded']} ({100 * s['bounded_fraction']:.1f} %); "
        f"force error RMS within {100 * s['tolerance']:g} % of Fd: {s['within_tolerance']} "
        f"({100 * s['within_fraction']:.1f} %)",
        "",
        "| quantity | min | median | p90 | p99 | max |",
        "|---|---|---|---|---|---|",
    ]
    for key, label, scale in (
        ("force_error_rms", "force error RMS [N]", 1.0),
        ("position_error_rms", "position error RMS [mm]", 1e3),
        ("torque_peak", "torque peak [N m]", 1.0),
    ):
        d = s[key]
        if d:
            cells = " | ".join(f"{scale * d[k]:.3g}" for k in ("min", "p50", "p90", "p99", "max"))
            lines.append(f"| {label} | {cells} |")
    return "\n".join(lines) + "\n"


def plot_sweep(rows: list[dict[str, Any]], path: Path, tolerance: float) -> Path:
    """Distributions of the force and position errors of the bounded runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("status") == "ok"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    fe = np.array([r["force_error_rms"] for r in ok])
    pe = 1e3 * np.array([r["position_error_rms"] for r in ok])
    if fe.size:
        lo = max(fe.min(), 1e-12)
        hi = max(fe.max(), 1.01 * lo)  # one run, or all alike: still a non-empty range
        bins = np.logspace(np.log10(lo), np.log10(hi), 30)
        a.hist(fe, bins=bins, color="C0")
        a.set_xscale("log")
        fd = np.mean([r.get("force_desired_mean", 0) for r in ok])
        a.axvline(tolerance * fd, color="C3", ls="--", label=f"{100 * tolerance:g} % of Fd")
        a.legend()
    a.set_xlabel("force error RMS [N]")
    a.set_ylabel("runs")
    if pe.size:
        lo, hi = float(pe.min()), float(pe.max())
        if hi <= lo:  # all runs alike: a small range around the value
            lo, hi = lo - 1e-6 * max(abs(lo), 1e-9), hi + 1e-6 * max(abs(hi), 1e-9)
        b.hist(pe, bins=np.linspace(lo, hi, 31), color="C2")
    b.set_xlabel("position error RMS [mm]")
    b.set_ylabel("runs")
    fig.suptitle(f"{len(ok)} of {len(rows)} runs bounded")
    from hybridnn.reports.plots import save_figure

    return save_figure(fig, path)


def sweep(
    scenario: str | Path,
    runs: int,
    perturbation: Perturbation,
    out: str | Path,
    *,
    overrides: list[str] | None = None,
    duration: float | None = None,
    executor: Executor | None = None,
    workers: int = 2,
    tolerance: float = 0.01,
    progress: bool = True,
) -> dict[str, Any]:
    """Run ``runs`` seeded perturbed copies of a scenario; resume what ``out`` already has.

    Returns:
        The summary (see :func:`summarize`); ``out`` gets ``runs.jsonl``,
        ``summary.json``, ``summary.md`` and ``sweep.png``.

    Raises:
        ConfigurationError: for ``runs < 1`` or ``workers < 1``.
        ScenarioError: if the scenario file itself is bad (checked before any run).
    """
    from tqdm import tqdm

    from hybridnn.scenarios.build import load_scenario

    if runs < 1 or workers < 1:
        raise ConfigurationError(f"runs and workers must be >= 1, got {runs} and {workers}")
    overrides = list(overrides or [])
    load_scenario(scenario, overrides)  # fail early, once, on a bad file
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "runs.jsonl"
    done = {r["seed"]: r for r in _read_rows(log_path) if "seed" in r}
    todo = [s for s in range(runs) if s not in done]
    bar = tqdm(total=runs, initial=runs - len(todo), desc="sweep", unit="run", disable=not progress)
    pool = executor or (ProcessPoolExecutor(max_workers=workers) if todo else None)
    try:
        futures: dict[Future[Any], int] = (
            {
                pool.submit(run_one, str(scenario), s, perturbation.draw(s), overrides, duration): s
                for s in todo
            }
            if pool is not None
            else {}
        )
        with log_path.open("a") as fh:
            for fut in as_completed(futures):
                row = fut.result()
                fh.write(json.dumps(row) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
                done[row["seed"]] = row
                bar.update()
    finally:
        bar.close()
        if executor is None and pool is not None:
            pool.shutdown(cancel_futures=True)
    rows = [done[s] for s in sorted(done) if s < runs]
    summary = summarize(rows, tolerance)
    summary["perturbation"] = asdict(perturbation)
    summary["scenario"] = str(scenario)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    atomic_write_text(out / "summary.md", summary_markdown(summary))
    plot_sweep(rows, out / "sweep.png", tolerance)
    return summary
