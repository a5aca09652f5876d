"""The ``hybridnn`` command line.

Exit codes (`EXIT_CODES`): 0 ok (every run within its limits and on target); 1 a
run failed (it left its limits: effort, joint range, force bound, speed; its files are
written, its reason printed; for ``compare``, the controller under test, ``hybridnn``);
2 refused (bad input or a task the arm cannot do: one ``hybridnn: error:`` line, nothing
simulated); 3 off target (every run within its limits, one far from its target, with a
warning line; ``reproduce`` exits 0 for the paper's own off-target case); 4 a plugin did not
load (``--plugin``, ``HYBRIDNN_PLUGINS`` or an installed one: one line); 5 an unexpected
error (a bug, here or in a plugin: one line naming it and the file that holds its
traceback, ``error.log`` in the output folder or a temporary file; ``-v`` prints it too);
130 interrupted by SIGINT and 143 by SIGTERM (what was done is kept; a sweep says how to
resume).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import os
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import Any, NoReturn

from hybridnn.cli import commands
from hybridnn.cli.failure import report_unexpected
from hybridnn.exceptions import HybridNNError, Interrupted, PluginError
from hybridnn.scenarios.registry import (
    CONTINUOUS,
    CONTROLLERS,
    DEFAULT_CONTROLLERS,
    PLUGIN_GROUP,
    PLUGINS_ENV,
    load_plugin,
    load_plugins,
)
from hybridnn.simulation.loop import MODES

#: What ``hybridnn``'s exit codes mean (the package documentation and ``--help`` show it).
EXIT_CODES = {
    0: "ok: every run within its limits and on target",
    1: "failed: a run left its limits (effort, joint range, force bound, speed); for "
    "compare, the controller under test's (the first named)",
    2: "refused: bad input, or a task the arm cannot do (nothing simulated)",
    3: "off target: within its limits, but far from its target",
    4: "a plugin did not load (--plugin, HYBRIDNN_PLUGINS or an installed one)",
    5: "unexpected error: one line names it and the file with its traceback (-v prints it)",
    130: "interrupted (SIGINT; 143 for SIGTERM): what was done is kept",
}
#: The exit code of a plugin that did not load, and of an unexpected error.
PLUGIN_FAILED, UNEXPECTED = 4, 5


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


def _add_scenario_options(p: argparse.ArgumentParser, what: str) -> None:
    """``--set``, ``--duration`` and ``--plugin`` of the commands that build a scenario."""
    p.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE",
        help="import MODULE (a module's name or a .py file) before the scenario is read, so "
        "the controllers, plants and surfaces it registers are valid names (repeatable; "
        f"installed packages' {PLUGIN_GROUP} entry points load by themselves)",
    )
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
        epilog="exit codes:\n" + "\n".join(f"  {c:>3}  {m}" for c, m in EXIT_CODES.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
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
    rep.set_defaults(func=commands.reproduce_command)

    run = sub.add_parser("run", help="run a scenario file (any arm, any plane)")
    run.add_argument("scenario", help="scenario TOML file")
    run.add_argument("--out", default=None, help="output folder (default: out/<scenario name>)")
    _add_scenario_options(run, "e.g. controller.compensator=nn")
    run.add_argument(
        "--weights",
        default=None,
        help="start the network from what a run learned (its folder, weights.json or .npz)",
    )
    run.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _add_view_options(run, True)
    run.set_defaults(func=commands.run_command)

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
    sw.set_defaults(func=commands.sweep_command)

    cmp_ = sub.add_parser(
        "compare", help="the paper's controller beside Raibert-Craig and impedance"
    )
    cmp_.add_argument("scenario", help="scenario TOML file")
    cmp_.add_argument(
        "--controllers",
        default=None,
        help="comma-separated, of: "
        + ", ".join([CONTROLLERS.library[0], CONTINUOUS, *CONTROLLERS.library[1:]])
        + " or a controller registered by a plugin (default: "
        + ", ".join(DEFAULT_CONTROLLERS)
        + "); the first is the one under test, whose status is the exit code",
    )
    cmp_.add_argument("--out", default="out/compare", help="output folder")
    _add_scenario_options(cmp_, "for every controller")
    cmp_.set_defaults(func=commands.compare_command)

    view = sub.add_parser("view", help="replay a run in meshcat, or export it as an HTML page")
    view.add_argument("run", help="a run folder (with trajectory.npz) or a trajectory .npz file")
    view.add_argument("--html", default=None, help="write a self-contained HTML replay instead")
    view.add_argument("--speed", type=_POSITIVE, default=1.0, help="replay speed factor")
    view.add_argument("--once", action="store_true", help="replay once and exit")
    _add_view_options(view, False)
    view.set_defaults(func=commands.view_command)

    ins = sub.add_parser(
        "inspect", help="an arm's joints, limits, frames and tool pose, and a scenario to start"
    )
    ins.add_argument(
        "arm", help="an example-robot-data name (panda, ur5, ...), two_link_planar, or a URDF"
    )
    ins.add_argument("--frame", default=None, help="the tool frame (default: the arm's tool)")
    ins.set_defaults(func=commands.inspect_command)

    tool = sub.add_parser(
        "identify-tool", help="a tool's mass and centre of mass from static wrist-sensor readings"
    )
    tool.add_argument("readings", help="JSON: the arm, the sensor frame and the readings")
    tool.set_defaults(func=commands.identify_tool_command)

    comp = sub.add_parser("compile", help="compile and cache the kernels ahead of the first run")
    comp.set_defaults(func=commands.compile_command)
    return parser


@contextlib.contextmanager
def _plugins(args: argparse.Namespace) -> Iterator[None]:
    """The command's ``--plugin`` modules and the installed plugins loaded, before it runs.

    Its worker processes get the same (``HYBRIDNN_PLUGINS``, for the command's time).

    Raises:
        PluginError: for one that does not load.
    """
    given = [os.path.abspath(p) if p.endswith(".py") else p for p in getattr(args, "plugin", [])]
    for plugin in given:
        load_plugin(plugin, "--plugin")
    before = os.environ.get(PLUGINS_ENV)
    if given:
        os.environ[PLUGINS_ENV] = os.pathsep.join([*filter(None, [before]), *given])
    try:
        if hasattr(args, "plugin"):  # a command that builds a scenario: its plugins up front
            load_plugins()
        yield
    finally:
        if given and before is None:
            os.environ.pop(PLUGINS_ENV, None)
        elif given and before is not None:
            os.environ[PLUGINS_ENV] = before


def _run(args: argparse.Namespace) -> int:
    """The command, in its plugins, signals and warnings; its exit code."""
    with Interrupted.on_signals(), warnings.catch_warnings(), _plugins(args):
        warnings.showwarning = _warn
        code = int(args.func(args))
        if code in (0, 1, commands.OFF_TARGET):  # it ran: the kernels are compiled now
            from hybridnn.studies.compiling import mark_cached

            mark_cached()
        return code


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run, turn errors into one clear line and an exit code.

    Library errors exit 2 (a plugin's 4), an unexpected exception 5 with its traceback in
    a file ([`report_unexpected`][hybridnn.cli.failure.report_unexpected]).
    """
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
        return _run(args)
    except Interrupted as exc:
        print(f"hybridnn: interrupted ({exc.signame}){exc.detail}", file=sys.stderr)
        return 128 + exc.signum
    except PluginError as exc:
        print(f"hybridnn: error: {exc}", file=sys.stderr)
        return PLUGIN_FAILED
    except HybridNNError as exc:
        print(f"hybridnn: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hybridnn: interrupted (SIGINT)", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: one line, the traceback kept in a file
        print(report_unexpected(exc, args, verbose=args.verbose), file=sys.stderr)
        return UNEXPECTED


if __name__ == "__main__":
    sys.exit(main())
