"""Where an arm comes from, and what its URDF must hold: frames, joints, masses.

Pinocchio parses the URDF; its parser reports problems on file descriptor 2, which is
captured so that a [`RobotLoadError`][] carries them.
[`RobotSource`][] is what a run stores to rebuild its arm (viewers, saved runs).
"""

from __future__ import annotations

import contextlib
import math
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
from hybridnn.exceptions import (
    ConfigurationError,
    InvalidFrameError,
    InvalidJointError,
    RobotLoadError,
    UnknownRobotError,
)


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


def _check_inertial_values(xml: bytes | str, label: str) -> None:
    """Refuse a link whose ``<mass>`` or ``<inertia>`` is not a finite number.

    urdfdom reads an unparsable value as 0 (and drops the inertial), so this reads the
    text itself and names the link.
    """
    from lxml import etree

    try:
        root = etree.fromstring(xml.encode() if isinstance(xml, str) else xml)
    except etree.XMLSyntaxError:
        return  # the parser reports it
    for link in root.iter("link"):
        for tag in ("mass", "inertia"):
            for node in link.iterfind(f"inertial/{tag}"):
                for attr, raw in node.attrib.items():
                    try:
                        ok = math.isfinite(float(raw))
                    except ValueError:
                        ok = False
                    if not ok:
                        raise RobotLoadError(
                            f"URDF {label}: link {link.get('name')!r} has {tag} {attr}="
                            f"{raw!r}: not a finite number"
                        )


def parse_urdf(kind: str, value: str, label: str) -> pin.Model:
    """Parse a URDF file (``kind="urdf"``) or text (``"xml"``) with Pinocchio.

    Raises:
        RobotLoadError: with the parser's own messages (captured from stderr).
        RobotLoadError: for a link whose mass or inertia is not a finite number.
    """
    _check_inertial_values(Path(value).read_bytes() if kind == "urdf" else value, label)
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


def check_inertias(model: pin.Model) -> None:
    """Refuse masses and inertias that make no physical sense, naming the link.

    A link's mass must be finite and >= 0 and its rotational inertia finite and positive
    semi-definite; and every moving joint must carry some mass or inertia beyond it (else
    the inertia matrix is singular).

    Raises:
        ConfigurationError: naming the link (or the joint) and what is wrong.
    """
    links: dict[int, list[str]] = {}
    for f in model.frames:
        if f.type == pin.FrameType.BODY:
            links.setdefault(int(f.parentJoint), []).append(f.name)
    carried = np.zeros(model.njoints)  # mass + inertia trace of each joint's subtree
    for jid in range(model.njoints - 1, 0, -1):
        inertia = model.inertias[jid]
        mass, rot = float(inertia.mass), np.asarray(inertia.inertia, dtype=float)
        name = "/".join(links.get(jid, [])) or model.names[jid]
        if not np.isfinite(mass) or mass < 0:
            raise ConfigurationError(
                f"link {name!r} has mass {mass!r}: a mass must be finite and >= 0",
                param="urdf",
            )
        if not np.all(np.isfinite(rot)) or np.linalg.eigvalsh(0.5 * (rot + rot.T)).min() < -1e-12:
            raise ConfigurationError(
                f"link {name!r} has inertia {rot.round(6).tolist()}: it must be finite and "
                "positive semi-definite",
                param="urdf",
            )
        carried[jid] += mass + float(np.trace(rot))
        carried[model.parents[jid]] += carried[jid]
    for jid in range(1, model.njoints):
        if model.joints[jid].nv and carried[jid] <= 0.0:
            raise ConfigurationError(
                f"joint {model.names[jid]!r} moves no mass (links beyond it weigh nothing): "
                "the inertia matrix would be singular; give the links masses or lock the joint",
                param="urdf",
            )


#: Which frame a name means when several Pinocchio frames share it (a link and the fixed
#: joint that carries it, as in z1's ``gripperStator``): the most specific kind first.
_FRAME_PREFERENCE = (pin.FrameType.OP_FRAME, pin.FrameType.BODY, pin.FrameType.FIXED_JOINT)


def resolve_frame(model: pin.Model, name: str) -> int:
    """The id of frame ``name``; of its operational or body frame if several share it.

    Raises:
        InvalidFrameError: for a name no frame has, or one several frames of the same
            kind share (listing the frames).
    """
    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    if not ids:
        raise InvalidFrameError(name, [f.name for f in model.frames])
    if len(ids) == 1:
        return ids[0]
    for kind in _FRAME_PREFERENCE:
        of_kind = [i for i in ids if model.frames[i].type == kind]
        if len(of_kind) == 1:
            return of_kind[0]
    kinds = ", ".join(str(model.frames[i].type).rsplit(".", 1)[-1] for i in ids)
    raise InvalidFrameError(name, [f"{name} ({k})" for k in kinds.split(", ")])
