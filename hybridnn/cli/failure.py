"""What an unexpected exception leaves: one line on stderr and its traceback in a file.

An exception that is not one of the library's own errors is a bug (of hybridnn, or of a
plugin's code): the command ends with one line naming the exception, the innermost place
it was raised and the file that holds the whole traceback, ``error.log`` in the command's
output folder when it has one, else a file of the system's temporary folder. ``-v``
prints the traceback as well.
"""

from __future__ import annotations

import argparse
import datetime
import os
import sys
import tempfile
import traceback
from pathlib import Path

#: The traceback's file in a command's output folder.
ERROR_LOG = "error.log"


def output_folder(args: argparse.Namespace) -> Path | None:
    """The command's output folder if it exists (``--out``; ``run``'s default too)."""
    out = getattr(args, "out", None)
    if out is None and getattr(args, "command", None) == "run":
        out = Path("out") / Path(args.scenario).stem  # run's default (commands.run_command)
    if out is None or not Path(out).is_dir():
        return None
    return Path(out)


def _write_log(text: str, folder: Path | None) -> Path:
    """``text`` in ``folder/error.log``, or in a new temporary file if that fails.

    Raises:
        OSError: if neither can be written.
    """
    if folder is not None:
        try:
            path = folder / ERROR_LOG
            path.write_text(text)
            return path
        except OSError:
            pass
    fd, name = tempfile.mkstemp(prefix="hybridnn-error-", suffix=".log")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    return Path(name)


def raised_at(exc: BaseException) -> str:
    """``file:line, in function`` of the innermost frame of ``exc``'s traceback."""
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return "an unknown place"
    f = frames[-1]
    return f"{f.filename}:{f.lineno}, in {f.name}"


def report_unexpected(exc: BaseException, args: argparse.Namespace, *, verbose: bool) -> str:
    """The text to print for an unexpected exception; its traceback written to a file.

    Args:
        exc: The exception.
        args: The command's parsed arguments (its output folder, if any).
        verbose: Put the traceback before the line.

    Returns:
        One line (after the traceback with ``verbose``).
    """
    tb = "".join(traceback.format_exception(exc))
    header = (
        f"hybridnn {getattr(args, 'command', '')} failed unexpectedly "
        f"({datetime.datetime.now().isoformat(timespec='seconds')})\n"
        f"command: {' '.join(sys.argv)}\npython {sys.version.split()[0]}\n\n"
    )
    try:
        where = f"the traceback is in {_write_log(header + tb, output_folder(args))}"
    except OSError as err:
        where = f"the traceback could not be written ({err})"
    first = (str(exc).strip().splitlines() or [""])[0]
    what = f"{type(exc).__name__}: {first}" if first else type(exc).__name__
    line = (
        f"hybridnn: unexpected error in `{getattr(args, 'command', 'hybridnn')}`: {what} "
        f"(at {raised_at(exc)}); {where}"
    )
    if verbose:
        return f"{tb.rstrip()}\n{line}"
    return f"{line} (-v prints it)"
