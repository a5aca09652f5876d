"""The record of a closed-loop run, saved to and loaded from ``.npz``."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from hybridnn.exceptions import HybridNNError

_ARRAYS = (
    "t",
    "q",
    "v",
    "x",
    "x_desired",
    "position",
    "force",
    "force_desired",
    "tau",
    "r",
    "weight_norm_W",
    "weight_norm_V",
    "condition",
    "damping",
    "nullspace_error",
    "force_measured",
)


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
        force: True contact force ``(N, p)`` [N].
        force_desired: Desired force ``(N, p)`` [N].
        tau: Commanded torques ``(N, nv)`` [N m].
        r: Filtered error ``(N, nv)`` [rad/s].
        weight_norm_W: ``|W|_F`` (NaN without a network), ``(N,)``.
        weight_norm_V: ``|V|_F`` (NaN without a network), ``(N,)``.
        condition: Condition number of ``J``, ``(N,)``.
        damping: Damping of ``J+``, ``(N,)``.
        nullspace_error: ``|J- (q' - qd')|`` [rad/s], ``(N,)``.
        force_measured: The force the controller was given (with sensor faults) [N].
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
    tau: np.ndarray
    r: np.ndarray
    weight_norm_W: np.ndarray
    weight_norm_V: np.ndarray
    condition: np.ndarray
    damping: np.ndarray
    nullspace_error: np.ndarray
    force_measured: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write an ``.npz`` file atomically (a temporary file, then a rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: getattr(self, k) for k in _ARRAYS}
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
                arrays = {k: z[k] for k in _ARRAYS}
        except (KeyError, ValueError, OSError) as exc:
            raise HybridNNError(f"{path} is not a hybridnn trajectory: {exc}") from exc
        return cls(**arrays, meta=meta)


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


assert {f.name for f in fields(Trajectory)} == {*_ARRAYS, "meta"}
