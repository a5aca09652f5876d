"""The ``hybridnn`` command line.

Exit codes (:data:`EXIT_CODES`): 0 ok (every run within its limits and on target); 1 a
run failed (it left its limits: effort, joint range, force bound, speed; its files are
written, its reason printed); 2 refused (bad input or a task the arm cannot do: one
``hybridnn: error:`` line, nothing simulated); 3 off target (every run within its limits,
one far from its target, with a warning line; ``reproduce`` exits 0 for the paper's own
off-target case); 130 interrupted by SIGINT and 143 by SIGTERM (what was done is kept; a
sweep says how to resume).
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from hybridnn.exceptions import HybridNNError, Interrupted
from hybridnn.simulation.loop import MODES

#: What ``hybridnn``'s exit codes mean (the package documentation and ``--help`` show it).
EXIT_CODES = {
    0: "ok: every run within its limits and on target",
    1: "failed: a run left its limits (effort, joint range, force bound, speed)",
    2: "refused: bad input, or a task the arm cannot do (nothing simulated)",
    3: "off target: within its limits, but far from its target",
    130: "interrupted (SIGINT; 143 for SIGTERM): what was done is kept",
}
OFF_TARGET = 3


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one ``hybridnn: error:`` line, exit 2."""

    def error(self, message: str) -> NoReturn:  # noqa: D102 - argparse's hook
        self.exit(2, f"hybridnn: error: {self.prog.removeprefix('hybridnn ')}: {message}\n")


def _number(kind: type, low: float, strict: bool) -> Callable[[str], Any]:
    """An argparse type: a number of ``kind`` above ``low`` (``> low`` if strict)."""

    def parse(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(value) or value < low or (strict and value == low):
            raise argparse.ArgumentTypeError(
                f"must be {'>' if strict else '>='} {low:g}, got {text}"
            )
        return value

    return parse


_POSITIVE = _number(float, 0.0, True)
_NONNEGATIVE = _number(float, 0.0, False)
_COUNT = _number(int, 1, False)


_SHOW = warnings.showwarning


def _warn(message: Warning | str, category: type[Warning], *args: Any, **kwargs: Any) -> None:
    """The library's own warnings as one ``hybridnn: warning:`` line on stderr."""
    if category is UserWarning:
        print(f"hybridnn: warning: {message}", file=sys.stderr)
    else:
        _SHOW(message, category, *args, **kwargs)


def _live_viewer(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from hybridnn.reports.live import LiveViewer

    viewer = LiveViewer(fps=args.fps, open_browser=args.open)
    print(f"meshcat viewer: {viewer.url}", flush=True)
    return viewer


def _reproduce(args: argparse.Namespace) -> int:
    from hybridnn.files import output_dir
    from hybridnn.scenarios.paper import CASES
    from hybridnn.studies.reproduce import reproduce, summary_table

    t0 = time.perf_counter()
    output_dir(args.out)
    viewer = _live_viewer(args) if args.view else None
    try:
        rows = reproduce(
            args.out,
            args.case or list(CASES),
            jobs=1 if viewer else args.jobs,
            progress=not args.quiet,
            viewer=viewer,
            duration=args.duration,
            dt=args.dt,
            mode=args.mode,
            start_offset=args.start_offset,
        )
    finally:
        if viewer is not None:
            viewer.close()
    print(summary_table(rows))
    print(
        f"wrote {args.out}/ (summary.md, figures, one folder per case) "
        f"in {time.perf_counter() - t0:.1f} s"
    )
    return 1 if any(r["status"] == "failed" for r in rows) else 0


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from hybridnn.files import output_dir
    from hybridnn.reports.plots import standard_figures
    from hybridnn.scenarios.build import (
        build_scenario,
        check_duration,
        load_scenario,
        run_scenario,
    )
    from hybridnn.simulation.run_folder import write_run
    from hybridnn.studies.reproduce import summary_table

    scenario = load_scenario(args.scenario, args.set)
    out = output_dir(args.out or Path("out") / Path(args.scenario).stem)
    check_duration(scenario, args.duration, "--duration")
    built = build_scenario(scenario, args.duration)
    check = built.plant.describe().get("plant", {}).get("contact_check")
    if check:  # the MuJoCo contact's static stiffness, measured at the start
        print(
            f"contact check: {check['force']:.4f} N at {1e3 * check['penetration']:.4f} mm "
            f"(stiffness x penetration: {check['expected']:.4f} N)"
        )
    viewer = _live_viewer(args) if args.view else None
    try:
        callback = None
        if viewer is not None:
            from hybridnn.studies.viewing import scene_for

            duration = args.duration or scenario.duration
            callback = viewer.simulation_callback(
                scene_for(built.plant, built.controller, duration)
            )
        traj = run_scenario(
            scenario,
            duration=args.duration,
            progress=not args.quiet,
            built=built,
            callback=callback,
        )
    finally:
        if viewer is not None:
            viewer.close()
    metrics = write_run(traj, out)
    standard_figures(traj, out, traj.meta.get("title", ""))
    print(summary_table([metrics]))
    if traj.meta.get("interrupted"):
        raise Interrupted(traj.meta["interrupted"], f": {metrics['reason']}; written to {out}/")
    if metrics["status"] == "failed":
        print(f"hybridnn: run failed: {metrics['reason']}", file=sys.stderr)
    elif metrics["status"] == "off-target":
        print(f"hybridnn: warning: run off target: {metrics['reason']}", file=sys.stderr)
    print(f"wrote {out}/ (metrics.json, trajectory.npz, force/position/joints/torques.png)")
    return {"failed": 1, "off-target": OFF_TARGET}.get(metrics["status"], 0)


def _view(args: argparse.Namespace) -> int:
    from pathlib import Path

    from hybridnn.exceptions import RunFileError
    from hybridnn.files import output_file
    from hybridnn.reports.html_export import export_html
    from hybridnn.simulation.trajectory import Trajectory

    src = Path(args.run)
    path = src / "trajectory.npz" if src.is_dir() else src
    if not path.is_file():
        raise RunFileError(f"no trajectory at {path} (give a run folder or a .npz file)")
    if args.html:
        output_file(args.html, "--html")
    traj = Trajectory.load(path)
    if args.html:
        out = export_html(traj, args.html, speed=args.speed)
        print(f"wrote {out} (self-contained; open it in a browser, add #t=SECONDS to pause there)")
        return 0
    viewer = _live_viewer(args)
    try:
        while True:
            viewer.replay(traj, speed=args.speed)
            if args.once:
                break
            print("replayed; replaying again (Ctrl-C to stop)", flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from hybridnn.studies.executors import make_executor
    from hybridnn.studies.sweep import Perturbation, summary_markdown, sweep

    executor = make_executor(args.engine, args.address, args.workers)
    summary = sweep(
        args.scenario,
        args.runs,
        Perturbation.parse(args.perturb),
        args.out,
        overrides=args.set,
        duration=args.duration,
        workers=args.workers,
        tolerance=args.tolerance,
        progress=not args.quiet,
        force_new=args.force_new,
        append=args.append,
        executor=executor,
    )
    print(summary_markdown(summary))
    print(f"wrote {args.out}/ (runs.jsonl, summary.json, summary.md, sweep.png)")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from hybridnn.files import output_dir
    from hybridnn.scenarios.build import check_duration, load_scenario
    from hybridnn.studies.compare import CONTROLLERS, compare, compare_table

    names = args.controllers.split(",") if args.controllers else list(CONTROLLERS)
    scenario = load_scenario(args.scenario, args.set)
    output_dir(args.out)
    check_duration(scenario, args.duration, "--duration")
    rows = compare(scenario, names, args.out, duration=args.duration)
    print(compare_table(rows))
    print(f"wrote {args.out}/ (compare.md, compare.json, compare.png)")
    return 1 if any(r["status"] == "failed" for r in rows) else 0


def _add_scenario_options(p: argparse.ArgumentParser, what: str) -> None:
    """``--set`` (repeatable key overrides) and ``--duration`` of the scenario commands."""
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help=f"override a scenario key (repeatable), {what}",
    )
    p.add_argument("--duration", type=_POSITIVE, default=None, help="override the duration [s]")


def _add_view_options(p: argparse.ArgumentParser, live_flag: bool) -> None:
    if live_flag:
        p.add_argument("--view", action="store_true", help="show the run live in meshcat")
    p.add_argument("--fps", type=_POSITIVE, default=30.0, help="viewer frames per wall second")
    p.add_argument("--open", action="store_true", help="open the viewer in a web browser")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    from hybridnn.scenarios.paper import CASES, DURATION
    from hybridnn.studies.executors import ENGINES

    parser = _Parser(
        prog="hybridnn",
        description="Neural-network hybrid force/position control (Kumar et al., IJPEM 2011).",
        epilog="exit codes: " + "; ".join(f"{c} {m}" for c, m in EXIT_CODES.items()),
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = parser.add_subparsers(dest="command", required=True)

    rep = sub.add_parser("reproduce", help="reproduce the paper's simulations (Figs. 3-14)")
    rep.add_argument(
        "--case", action="append", choices=list(CASES), help="a case (repeatable); all by default"
    )
    rep.add_argument("--out", default="out/paper", help="output folder (default: out/paper)")
    rep.add_argument("--duration", type=_POSITIVE, default=DURATION, help="simulated time [s]")
    rep.add_argument("--dt", type=_POSITIVE, default=1e-3, help="integration step [s]")
    rep.add_argument(
        "--mode",
        choices=MODES,
        default="continuous",
        help="controller inside each integration stage (paper) or sampled",
    )
    rep.add_argument(
        "--start-offset", type=_NONNEGATIVE, default=0.0, help="start this far off the wall [m]"
    )
    rep.add_argument("--jobs", type=_COUNT, default=None, help="worker processes (>= 1)")
    rep.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _add_view_options(rep, True)
    rep.set_defaults(func=_reproduce)

    run = sub.add_parser("run", help="run a scenario file (any arm, any plane)")
    run.add_argument("scenario", help="scenario TOML file")
    run.add_argument("--out", default=None, help="output folder (default: out/<scenario name>)")
    _add_scenario_options(run, "e.g. controller.compensator=nn")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _add_view_options(run, True)
    run.set_defaults(func=_run)

    sw = sub.add_parser("sweep", help="Monte-Carlo robustness sweep of a scenario")
    sw.add_argument("scenario", help="scenario TOML file")
    sw.add_argument("--runs", type=_COUNT, default=100, help="number of seeded runs")
    sw.add_argument(
        "--perturb",
        default="mass=0.3,stiffness=2,noise=0.1",
        help="NAME=VALUE,...: mass (+-fraction), stiffness (factor), noise [N], start [m]",
    )
    sw.add_argument("--out", default="out/sweep", help="output folder (resumes what it has)")
    sw.add_argument("--workers", type=_COUNT, default=os.cpu_count() or 1, help="worker processes")
    sw.add_argument(
        "--tolerance",
        type=_POSITIVE,
        default=0.01,
        help="force error RMS within this fraction of Fd counts as reached",
    )
    _add_scenario_options(sw, "for every run")
    sw.add_argument(
        "--engine",
        choices=ENGINES,
        default="local",
        help="local processes, or a Dask or Ray cluster (extras hybridnn[dask], [ray])",
    )
    sw.add_argument(
        "--address",
        default=None,
        help="the cluster's address (Dask scheduler tcp://HOST:8786, Ray ray://HOST:10001); "
        "a local cluster of --workers if omitted",
    )
    resume = sw.add_mutually_exclusive_group()
    resume.add_argument(
        "--force-new",
        action="store_true",
        help="start over in --out although it holds runs of other settings (kept aside)",
    )
    resume.add_argument(
        "--append",
        action="store_true",
        help="add runs to --out although it holds runs of other settings",
    )
    sw.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(func=_sweep)

    cmp_ = sub.add_parser(
        "compare", help="the paper's controller beside Raibert-Craig and impedance"
    )
    cmp_.add_argument("scenario", help="scenario TOML file")
    cmp_.add_argument(
        "--controllers",
        default=None,
        help="comma-separated: hybridnn, hybridnn-continuous, raibert-craig, impedance",
    )
    cmp_.add_argument("--out", default="out/compare", help="output folder")
    _add_scenario_options(cmp_, "for every controller")
    cmp_.set_defaults(func=_compare)

    view = sub.add_parser("view", help="replay a run in meshcat, or export it as an HTML page")
    view.add_argument("run", help="a run folder (with trajectory.npz) or a trajectory .npz file")
    view.add_argument("--html", default=None, help="write a self-contained HTML replay instead")
    view.add_argument("--speed", type=_POSITIVE, default=1.0, help="replay speed factor")
    view.add_argument("--once", action="store_true", help="replay once and exit")
    _add_view_options(view, False)
    view.set_defaults(func=_view)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run, turn library errors into one clear line and exit code 2."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, or a bad option (already reported in one line)
        return int(exc.code or 0)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        with Interrupted.on_signals(), warnings.catch_warnings():
            warnings.showwarning = _warn
            return int(args.func(args))
    except Interrupted as exc:
        print(f"hybridnn: interrupted ({exc.signame}){exc.detail}", file=sys.stderr)
        return 128 + exc.signum
    except HybridNNError as exc:
        print(f"hybridnn: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hybridnn: interrupted (SIGINT)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
