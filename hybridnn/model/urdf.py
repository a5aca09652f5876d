"""Where an arm comes from: URDF files and text, example-robot-data, and the source record.

Pinocchio parses the URDF; its parser reports problems on file descriptor 2, which is
captured so that a :class:`~hybridnn.exceptions.RobotLoadError` carries them.
:class:`RobotSource` is what a run stores to rebuild its arm (viewers, saved runs).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from hybridnn._checks import vector
from hybridnn.exceptions import InvalidJointError, RobotLoadError, UnknownRobotError


@dataclass(frozen=True)
class RobotSource:
    """Where a model came from, enough to build it again (for viewers and saved runs).

    Attributes:
        kind: ``"urdf"`` (a file path), ``"xml"`` (URDF text) or ``"example-robot-data"``.
        value: The path, the URDF text or the example-robot-data name.
        package_dirs: Folders searched for ``package://`` mesh paths.
    """

    kind: Literal["urdf", "xml", "example-robot-data"]
    value: str
    package_dirs: tuple[str, ...] = ()

    def urdf_text(self) -> str:
        """The URDF text of this source."""
        if self.kind == "xml":
            return self.value
        if self.kind == "urdf":
            return Path(self.value).read_text()
        return Path(erd_robots()[self.value]().df_path).read_text()


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Capture what C++ code writes to file descriptor 2 (the URDF parser reports there)."""
    out: list[str] = []
    try:
        fd = os.dup(2)
    except OSError:  # no real stderr (embedded interpreters): capture nothing
        yield out
        return
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(fd, 2)
            os.close(fd)
            tmp.seek(0)
            out.append(tmp.read().decode(errors="replace").strip())


def parse_urdf(kind: str, value: str, label: str) -> pin.Model:
    """Parse a URDF file (``kind="urdf"``) or text (``"xml"``) with Pinocchio.

    Raises:
        RobotLoadError: with the parser's own messages (captured from stderr).
    """
    with _captured_stderr() as err:
        try:
            model = (
                pin.buildModelFromUrdf(value) if kind == "urdf" else pin.buildModelFromXML(value)
            )
        except (ValueError, RuntimeError) as exc:
            failure: Exception | None = exc
        else:
            failure = None
    if failure is not None:
        detail = "; ".join(s for s in (*err, str(failure)) if s)
        raise RobotLoadError(f"cannot parse URDF {label}: {detail}") from failure
    return model


def erd_robots() -> dict[str, Any]:
    """example-robot-data's loaders by name."""
    from example_robot_data.robots_loader import ROBOTS

    return dict(ROBOTS)


@dataclass(frozen=True)
class LoadedURDF:
    """A parsed URDF and where it came from.

    Attributes:
        model: The full Pinocchio model.
        source: Its source record.
        reference: A reference posture of the full model (example-robot-data's), or None.
    """

    model: pin.Model
    source: RobotSource
    reference: np.ndarray | None = None


def load_urdf(kind: str, value: str, package_dirs: Sequence[str] = ()) -> LoadedURDF:
    """Parse a URDF file, URDF text or an example-robot-data arm.

    Args:
        kind: ``"urdf"`` (``value`` is a path), ``"xml"`` (URDF text) or
            ``"example-robot-data"`` (a name).
        value: The path, the text or the name.
        package_dirs: Folders searched for ``package://`` meshes (a file's own folder if
            empty; example-robot-data's package folder for its arms).

    Raises:
        RobotLoadError: for a missing file, empty text, a parse error or an unknown kind.
        UnknownRobotError: for a name example-robot-data does not have (lists them).
    """
    if kind == "urdf":
        path = Path(value).expanduser()
        if not path.is_file():
            raise RobotLoadError(f"URDF file not found: {path}")
        model = parse_urdf("urdf", str(path), str(path))
        dirs = tuple(package_dirs) or (str(path.parent),)
        return LoadedURDF(model, RobotSource("urdf", str(path.resolve()), dirs))
    if kind == "xml":
        if not isinstance(value, str) or not value.strip():
            raise RobotLoadError("URDF text is empty")
        model = parse_urdf("xml", value, "string")
        return LoadedURDF(model, RobotSource("xml", value, tuple(package_dirs)))
    if kind == "example-robot-data":
        robots = erd_robots()
        if value not in robots:
            raise UnknownRobotError(value, robots)
        loader = robots[value]()
        # Meshes are "package://example-robot-data/robots/...": the package folder's parent.
        dirs = (str(Path(loader.model_path).resolve().parent.parent),)
        model = parse_urdf("urdf", loader.df_path, loader.df_path)
        reference = np.asarray(loader.robot.q0, dtype=float)
        return LoadedURDF(model, RobotSource("example-robot-data", value, dirs), reference)
    raise RobotLoadError(f"unknown robot source kind {kind!r}")


def lock_joints(
    model: pin.Model, names: Sequence[str], configuration: npt.ArrayLike | None = None
) -> tuple[pin.Model, np.ndarray]:
    """The model with ``names`` locked, and the full-model configuration they keep.

    The locked joints keep their value in ``configuration`` (the neutral one if None).

    Raises:
        InvalidJointError: for an unknown joint (lists the joints).
        ShapeError: for a configuration of the wrong size.
    """
    q_ref = (
        pin.neutral(model)
        if configuration is None
        else vector(configuration, model.nq, "locked_configuration")
    )
    if not names:
        return model, q_ref
    ids = []
    for name in names:
        if not model.existJointName(name):
            raise InvalidJointError(name, list(model.names)[1:])
        ids.append(model.getJointId(name))
    return pin.buildReducedModel(model, ids, q_ref), q_ref


def reduce_configuration(full: pin.Model, reduced: pin.Model, q_full: npt.ArrayLike) -> np.ndarray:
    """The entries of a ``full``-model configuration that belong to ``reduced``'s joints."""
    q_full = vector(q_full, full.nq, "q_full")
    q = pin.neutral(reduced)
    for jid in range(1, reduced.njoints):
        src = full.joints[full.getJointId(reduced.names[jid])]
        dst = reduced.joints[jid]
        q[dst.idx_q : dst.idx_q + dst.nq] = q_full[src.idx_q : src.idx_q + src.nq]
    return q
