"""What each ``hybridnn`` subcommand does (the parser is in `hybridnn.cli.main`)."""

from __future__ import annotations

import argparse
import json
import sys
import time

from hybridnn.exceptions import ConfigurationError, Interrupted

#: The exit code of a run within its limits but far from its target.
OFF_TARGET = 3


def first_use() -> None:
    """Say so when this run will compile the kernels (a fresh install).

    Called once a command's input is accepted, so a refusal stays one error line.
    """
    from hybridnn.studies.compiling import NOTICE, kernels_cached

    if not kernels_cached():
        print(f"hybridnn: {NOTICE}", file=sys.stderr, flush=True)


def compile_command(args: argparse.Namespace) -> int:
    """``hybridnn compile``: the kernels compiled and cached ahead of the first run."""
    from hybridnn.studies.compiling import compile_kernels

    print(f"compiled the kernels in {compile_kernels():.1f} s; later runs load them", flush=True)
    return 0


def live_viewer(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    """A meshcat viewer for ``--view``, its address printed."""
    from hybridnn.reports.live import LiveViewer

    viewer = LiveViewer(fps=args.fps, open_browser=args.open)
    print(f"meshcat viewer: {viewer.url}", flush=True)
    return viewer


def reproduce_command(args: argparse.Namespace) -> int:
    """``hybridnn reproduce``: the paper's cases, figure by figure."""
    from hybridnn.files import output_dir
    from hybridnn.scenarios.paper import CASES
    from hybridnn.studies.reproduce import reproduce, summary_table

    t0 = time.perf_counter()
    output_dir(args.out)
    viewer = live_viewer(args) if args.view else None
    try:
        first_use()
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


def run_command(args: argparse.Namespace) -> int:
    """``hybridnn run``: one scenario file, its run folder written."""
    from pathlib import Path

    from hybridnn.files import check_output_dir, output_dir
    from hybridnn.reports.plots import standard_figures
    from hybridnn.scenarios.build import (
        build_scenario,
        check_duration,
        load_scenario,
        run_scenario,
    )
    from hybridnn.simulation.run_folder import write_run
    from hybridnn.studies.reproduce import summary_table

    sets = list(args.set or [])
    if args.weights is not None:  # as the key, the path made absolute (it is the shell's)
        sets.append(f"network.weights={json.dumps(str(Path(args.weights).resolve()))}")
    scenario = load_scenario(args.scenario, sets)
    out = check_output_dir(args.out or Path("out") / Path(args.scenario).stem)
    check_duration(scenario, args.duration, "--duration")
    built = build_scenario(scenario, args.duration)
    first_use()  # the scenario is accepted: what comes next may compile the kernels
    output_dir(out)  # made once the scenario is accepted
    check = built.plant.describe().get("plant", {}).get("contact_check")
    if check:  # the MuJoCo contact's static stiffness, measured at the start
        print(
            f"contact check: {check['force']:.4f} N at {1e3 * check['penetration']:.4f} mm "
            f"(stiffness x penetration: {check['expected']:.4f} N)"
        )
    viewer = live_viewer(args) if args.view else None
    try:
        callback = None
        if viewer is not None:
            from hybridnn.studies.viewing import scene_for

            duration = args.duration or scenario.duration
            solid = None if built.workpiece is None else built.workpiece.to_dict()  # as checked
            scene = scene_for(built.plant, built.hybrid, duration, workpiece=solid)
            callback = viewer.simulation_callback(scene)
        traj = run_scenario(
            scenario,
            duration=args.duration,
            progress=not args.quiet,
            built=built,
            callback=callback,
        )
        metrics = write_run(traj, out)
        standard_figures(traj, out, traj.meta.get("title", ""))
        print(summary_table([metrics]))
        if traj.meta.get("interrupted"):
            raise Interrupted(traj.meta["interrupted"], f": {metrics['reason']}; written to {out}/")
        if viewer is not None and sys.stdin.isatty():
            print(f"the viewer stays open at {viewer.url}; Ctrl-C to close it", flush=True)
            viewer.wait()
    finally:
        if viewer is not None:
            viewer.close()
    if metrics["status"] == "failed":
        print(f"hybridnn: run failed: {metrics['reason']}", file=sys.stderr)
    elif metrics["status"] == "off-target":
        print(f"hybridnn: warning: run off target: {metrics['reason']}", file=sys.stderr)
    print(f"wrote {out}/ (metrics.json, trajectory.npz, force/position/joints/torques.png)")
    return {"failed": 1, "off-target": OFF_TARGET}.get(metrics["status"], 0)


def view_command(args: argparse.Namespace) -> int:
    """``hybridnn view``: replay a run folder in meshcat."""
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
    viewer = live_viewer(args)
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


def sweep_command(args: argparse.Namespace) -> int:
    """``hybridnn sweep``: seeded perturbed copies of a scenario."""
    from hybridnn.scenarios.build import check_duration, load_scenario
    from hybridnn.studies.executors import make_executor
    from hybridnn.studies.sweep import Perturbation, sweep
    from hybridnn.studies.sweep_summary import summary_markdown

    executor = make_executor(args.engine, args.address, args.workers)
    check_duration(load_scenario(args.scenario, args.set), args.duration, "--duration")
    first_use()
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


def compare_command(args: argparse.Namespace) -> int:
    """``hybridnn compare``: the controllers side by side on one scenario.

    Exits with the status of the first controller named (``hybridnn`` by default).
    """
    from hybridnn.files import check_output_dir
    from hybridnn.scenarios.build import check_duration, load_scenario
    from hybridnn.scenarios.registry import DEFAULT_CONTROLLERS
    from hybridnn.studies.compare import check_names, compare, compare_table, exit_status

    names = args.controllers.split(",") if args.controllers else list(DEFAULT_CONTROLLERS)
    try:
        check_names(names)
    except ConfigurationError as exc:
        raise ConfigurationError(f"--controllers {args.controllers}: {exc}") from exc
    scenario = load_scenario(args.scenario, args.set)
    check_output_dir(args.out)
    check_duration(scenario, args.duration, "--duration")
    first_use()
    rows = compare(scenario, names, args.out, duration=args.duration)
    print(compare_table(rows))
    print(f"wrote {args.out}/ (compare.md, compare.json, compare.png)")
    status = exit_status(rows)  # the controller under test's: a baseline failing is a result
    under = rows[0]
    if status == "failed":
        print(f"hybridnn: {under['controller']} failed: {under['reason']}", file=sys.stderr)
    elif status == "off-target":
        print(
            f"hybridnn: warning: {under['controller']} off target: {under['reason']}",
            file=sys.stderr,
        )
    return {"failed": 1, "off-target": OFF_TARGET}.get(status, 0)


def inspect_command(args: argparse.Namespace) -> int:
    """``hybridnn inspect``: what a scenario needs to know of an arm."""
    from hybridnn.studies.inspection import inspect_arm, report_text

    print(report_text(inspect_arm(args.arm, args.frame)), end="")
    return 0


def identify_tool_command(args: argparse.Namespace) -> int:
    """``hybridnn identify-tool``: a tool's mass and centre of mass by least squares."""
    from hybridnn.studies.inspection import identify_from_file

    print(identify_from_file(args.readings), end="")
    return 0
