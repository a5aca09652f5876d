"""Files a run writes: output folders checked up front, atomic writes, readable modes.

Every output path is checked, and its folder created, before anything is simulated
([`output_dir`][], [`output_file`][]), so a bad ``--out`` costs nothing. Results are
written atomically (a temporary file in the same folder, then a rename) with the mode a
plain ``open`` would give them (0644 under the usual umask 022), so a results folder can
be shared or served.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from hybridnn.exceptions import OutputError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_output_dir(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """Check that ``path`` can be an output folder, creating nothing.

    A run refused after this check leaves no empty folder behind.

    Raises:
        OutputError: if it, or one of its parents, is a file, or the nearest folder that
            exists is not writable.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{option} {p}: is a file, not a folder")
    for parent in p.parents:
        if parent.exists() and not parent.is_dir():
            raise OutputError(f"{option} {p}: {parent} is a file, not a folder")
    existing = next((q for q in (p, *p.parents) if q.exists()), Path.cwd())
    if not os.access(existing, os.W_OK):
        what = "the folder" if existing == p else f"{existing}"
        raise OutputError(f"{option} {p}: {what} is not writable")
    return p


def output_dir(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """Check that ``path`` can be an output folder and create it.

    Args:
        path: The folder.
        option: How errors name it (the command-line option it came from).

    Raises:
        OutputError: if it, or one of its parents, is a file, or it cannot be created.
    """
    p = check_output_dir(path, option)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{option} {p}: cannot create the folder: {exc.strerror}") from exc
    if not os.access(p, os.W_OK):
        raise OutputError(f"{option} {p}: the folder is not writable")
    return p


def output_file(path: str | os.PathLike[str], option: str) -> Path:
    """Check that ``path`` can be written as a file and create its folder.

    Raises:
        OutputError: if it is a folder, or its folder cannot be made.
    """
    p = Path(path)
    if p.is_dir():
        raise OutputError(f"{option} {p}: is a folder, not a file")
    output_dir(p.parent, option=f"{option} {p}: folder")
    return p


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str]) -> Iterator[BinaryIO]:
    """A binary file handle whose content replaces ``path`` only once it is all written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write a text file atomically, readable as a plain ``open`` would leave it."""
    with atomic_open(path) as fh:
        fh.write(text.encode())
    return Path(path)
