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

import contextlib
import fcntl
import hashlib
import json
import math
import os
import signal
import time
from collections.abc import Iterator
from concurrent.futures import Executor, Future, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hybridnn.exceptions import ConfigurationError, HybridNNError, Interrupted, OutputError
from hybridnn.files import atomic_write_text, output_dir
from hybridnn.reports.plots import plot_sweep
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.studies.executors import local_pool
from hybridnn.studies.sweep_summary import summarize, summary_markdown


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
        metrics = compute_metrics(traj)
        metrics["force_desired_mean"] = float(np.mean(np.abs(traj.force_desired)))
    except HybridNNError as exc:
        metrics = {"status": "failed", "reason": f"{type(exc).__name__}: {exc}"}
    row.update(metrics)
    return row


def read_runs(path: Path) -> list[dict[str, Any]]:
    """The runs of a ``runs.jsonl``; a torn last line (a kill mid-append) is cut off.

    Every record ends with a newline; text after the last newline is an append that was
    cut: the file is rewritten without it, so that run is redone and the next record
    starts on a line of its own.

    Raises:
        OutputError: for a line before the last that is not JSON (not a torn append).
    """
    if not path.is_file():
        return []
    *lines, torn = path.read_text().split("\n")
    rows = []
    for i, line in enumerate(lines):
        if line.strip():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError as exc:
                raise OutputError(f"{path}: line {i + 1} is not JSON; fix or remove it") from exc
    if torn:
        atomic_write_text(path, "".join(f"{line}\n" for line in lines))
    return rows


def manifest(
    scenario: str | Path,
    perturbation: Perturbation,
    overrides: list[str],
    duration: float | None,
) -> dict[str, Any]:
    """What defines a sweep's runs.

    The scenario file's content, the perturbation, the overrides, the duration and the
    code version.
    """
    from importlib.metadata import version

    __version__ = version("hybridnn")
    text = Path(scenario).read_text()
    return {
        "scenario": str(scenario),
        "scenario_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "perturbation": asdict(perturbation),
        "overrides": list(overrides),
        "duration": duration,
        "version": __version__,
    }


def _differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    keys = ("scenario_sha256", "perturbation", "overrides", "duration", "version")
    out = []
    for k in keys:
        if old.get(k) != new.get(k):
            what = "scenario file content" if k == "scenario_sha256" else k
            shown = (old.get(k), new.get(k)) if k != "scenario_sha256" else ("...", "...")
            out.append(f"{what} {shown[0]!r} -> {shown[1]!r}" if k != "scenario_sha256" else what)
    return out


@contextlib.contextmanager
def _lock(out: Path) -> Iterator[None]:
    """Keep a second sweep from writing the same folder at the same time."""
    fh = (out / ".lock").open("a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        holder = fh.read().strip() or "another process"
        fh.close()
        raise OutputError(
            f"{out}: another sweep (pid {holder}) is writing this folder; wait for it or "
            "give another --out"
        ) from None
    fh.seek(0)
    fh.truncate()
    fh.write(str(os.getpid()))
    fh.flush()
    try:
        yield
    finally:
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()


def _claim(out: Path, log_path: Path, info: dict[str, Any], force_new: bool, append: bool) -> None:
    """Make ``out`` this sweep's: its manifest written; old runs of other settings handled.

    They are moved aside (``force_new``), kept (``append``) or refused.

    Raises:
        OutputError: for runs of other settings, neither ``force_new`` nor ``append`` given.
    """
    old_path = out / "manifest.json"
    old = json.loads(old_path.read_text()) if old_path.is_file() else None
    if old is not None and log_path.is_file():
        diff = _differences(old, info)
        if diff and force_new:
            log_path.rename(out / f"runs.{time.strftime('%Y%m%d-%H%M%S')}.jsonl")
        elif diff and not append:
            raise OutputError(
                f"{out} holds runs of other settings ({'; '.join(diff)}); give --force-new "
                "to start over (the old runs are kept aside), --append to add to them, or "
                "another --out"
            )
    atomic_write_text(old_path, json.dumps(info, indent=2) + "\n")


def _run_all(
    executor: Executor | None,
    workers: int,
    todo: list[int],
    log_path: Path,
    done: dict[int, Any],
    bar: Any,
    runs: int,
    what: tuple[str, Perturbation, list[str], float | None],
) -> None:
    """Run the seeds ``todo`` on ``executor`` (or a pool of ``workers``), each logged.

    Raises:
        Interrupted: on SIGINT or SIGTERM, saying how many runs are kept.
    """
    scenario, perturbation, overrides, duration = what
    try:
        with contextlib.ExitStack() as stack, Interrupted.on_signals():
            pool = executor
            if pool is None and todo:
                pool = stack.enter_context(local_pool(workers))
            futures: dict[Future[Any], int] = {}
            if pool is not None:
                futures = {
                    pool.submit(run_one, scenario, s, perturbation.draw(s), overrides, duration): s
                    for s in todo
                }
            _collect(futures, log_path, done, bar)
    except KeyboardInterrupt as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else int(signal.SIGINT)
        kept = len({r["seed"] for r in read_runs(log_path) if r.get("seed", runs) < runs})
        raise Interrupted(
            signum,
            f": {kept} of {runs} runs kept in {log_path}; run the same command again to resume",
        ) from None


def _collect(
    futures: dict[Future[Any], int], log_path: Path, done: dict[int, Any], bar: Any
) -> None:
    """Append each finished run to the log as it comes (flushed and synced: nothing lost)."""
    with log_path.open("a") as fh:
        for fut in as_completed(futures):
            row = fut.result()
            fh.write(json.dumps(row) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
            done[row["seed"]] = row
            bar.update()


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
    force_new: bool = False,
    append: bool = False,
) -> dict[str, Any]:
    """Run ``runs`` seeded perturbed copies of a scenario; resume what ``out`` already has.

    ``out/manifest.json`` records what defines the runs ([`manifest`][]); resuming
    with other settings is refused unless ``force_new`` (the old runs are moved aside to
    ``runs.<time>.jsonl``) or ``append`` (kept and added to). A lock keeps a second writer
    out. On SIGINT or SIGTERM the workers are stopped and [`Interrupted`][] says how
    many runs are kept.

    Returns:
        The summary (see [`summarize`][]); ``out`` gets ``runs.jsonl``,
        ``manifest.json``, ``summary.json``, ``summary.md`` and ``sweep.png``.

    Raises:
        ConfigurationError: for ``runs < 1`` or ``workers < 1``.
        ScenarioError: if the scenario file itself is bad (checked before any run).
        OutputError: for an output folder that cannot be written, holds runs of other
            settings, or is locked by another sweep.
        Interrupted: on SIGINT or SIGTERM (the finished runs are kept).
    """
    from tqdm import tqdm

    from hybridnn.scenarios.build import check_duration, load_scenario, settle_window

    if runs < 1 or workers < 1:
        raise ConfigurationError(f"runs and workers must be >= 1, got {runs} and {workers}")
    overrides = list(overrides or [])
    loaded = load_scenario(scenario, overrides)  # fail early, once, on a bad file
    run = check_duration(loaded, duration, "--duration")
    out = output_dir(out)
    with _lock(out):
        log_path = out / "runs.jsonl"
        _claim(
            out, log_path, manifest(scenario, perturbation, overrides, duration), force_new, append
        )
        done = {r["seed"]: r for r in read_runs(log_path) if "seed" in r}
        settle_window(loaded, run)  # a shortened window is logged here, once
        todo = [s for s in range(runs) if s not in done]
        bar = tqdm(
            total=runs, initial=runs - len(todo), desc="sweep", unit="run", disable=not progress
        )
        try:
            _run_all(
                executor,
                workers,
                todo,
                log_path,
                done,
                bar,
                runs,
                (str(scenario), perturbation, overrides, duration),
            )
        finally:
            bar.close()
    rows = [done[s] for s in sorted(done) if s < runs]
    summary = summarize(rows, tolerance)
    summary["perturbation"] = asdict(perturbation)
    summary["scenario"] = str(scenario)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    atomic_write_text(out / "summary.md", summary_markdown(summary))
    plot_sweep(rows, out / "sweep.png", tolerance)
    return summary
