"""The record of a closed-loop run, saved to and loaded from ``.npz``."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hybridnn.exceptions import HybridNNError

#: The arrays every run records, whatever its controller.
ARRAYS = (
    "t",
    "q",
    "v",
    "x",
    "x_desired",
    "position",
    "force",
    "force_desired",
    "force_measured",
    "tau",
    "saturated",
)
_DIAG = "diag."  # prefix of a controller's own arrays in the .npz file


@dataclass
class Trajectory:
    """Samples of a run, one row per control step.

    Attributes:
        t: Time [s], ``(N,)``.
        q: Configuration ``(N, nq)``.
        v: Joint velocity ``(N, nv)`` [rad/s].
        x: Translational task position ``(N, 2 or 3)`` [m].
        x_desired: Its desired value [m].
        position: Tool point in the world ``(N, 3)`` [m].
        force: True compressive contact force ``(N, p)`` [N].
        force_desired: Desired force ``(N, p)`` [N].
        force_measured: The force the controller was given (with sensor faults) [N].
        tau: Commanded torques ``(N, nv)`` [N m].
        saturated: Whether a torque hit its limit, ``(N,)``.
        diagnostics: The controller's own per-step values, by name: for the hybrid
            controller ``r`` ``(N, nv)`` [rad/s], ``condition``, ``damping``,
            ``nullspace_error`` [rad/s] and the weight norms ``weight_norm_W``,
            ``weight_norm_V`` (with a network).
        meta: JSON-able settings: robot spec, surface, case, status, reason, ...
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    x: np.ndarray
    x_desired: np.ndarray
    position: np.ndarray
    force: np.ndarray
    force_desired: np.ndarray
    force_measured: np.ndarray
    tau: np.ndarray
    saturated: np.ndarray
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def empty(cls, nq: int, nv: int, p: int, nx: int = 3) -> Trajectory:
        """A run with no sample (stopped before its first step)."""
        z = np.zeros
        return cls(
            z(0), z((0, nq)), z((0, nv)), z((0, nx)), z((0, nx)), z((0, 3)),
            z((0, p)), z((0, p)), z((0, p)), z((0, nv)), z(0, dtype=bool),
        )  # fmt: skip

    def __len__(self) -> int:
        """Number of samples."""
        return int(self.t.shape[0])

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write an ``.npz`` file atomically (a temporary file, then a rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: getattr(self, k) for k in ARRAYS}
        arrays.update({_DIAG + k: v for k, v in self.diagnostics.items()})
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez_compressed(fh, meta=np.array(json.dumps(self.meta)), **arrays)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Trajectory:
        """Read a file written by :meth:`save`.

        Raises:
            HybridNNError: if the file is missing or is not a trajectory.
        """
        path = Path(path)
        if not path.is_file():
            raise HybridNNError(f"trajectory file not found: {path}")
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                arrays = {k: z[k] for k in ARRAYS}
                diagnostics = {k[len(_DIAG) :]: z[k] for k in z.files if k.startswith(_DIAG)}
        except (KeyError, ValueError, OSError) as exc:
            raise HybridNNError(f"{path} is not a hybridnn trajectory: {exc}") from exc
        return cls(**arrays, diagnostics=diagnostics, meta=meta)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write a text file atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
