"""The record of a closed-loop run, saved to and loaded from ``.npz``."""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hybridnn.exceptions import RunFileError
from hybridnn.files import atomic_open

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
            z(0),
            z((0, nq)),
            z((0, nv)),
            z((0, nx)),
            z((0, nx)),
            z((0, 3)),
            z((0, p)),
            z((0, p)),
            z((0, p)),
            z((0, nv)),
            z(0, dtype=bool),
        )

    def __len__(self) -> int:
        """Number of samples."""
        return int(self.t.shape[0])

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write an ``.npz`` file atomically (a temporary file, then a rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: getattr(self, k) for k in ARRAYS}
        arrays.update({_DIAG + k: v for k, v in self.diagnostics.items()})
        with atomic_open(path) as fh:
            np.savez_compressed(fh, meta=np.array(json.dumps(self.meta)), **arrays)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Trajectory:
        """Read a file written by [`save`][hybridnn.simulation.trajectory.Trajectory.save].

        Raises:
            RunFileError: if the file is missing or is not a trajectory (nothing in it is
                unpickled: a trajectory holds plain arrays and JSON metadata only).
        """
        path = Path(path)
        if not path.is_file():
            raise RunFileError(f"trajectory file not found: {path}")
        expected = "expected a trajectory.npz written by hybridnn run, reproduce or compare"
        try:
            with np.load(path, allow_pickle=False) as z:
                if not hasattr(z, "files"):
                    raise RunFileError(f"{path} is a plain array, not a trajectory; {expected}")
                missing = [k for k in ("meta", *ARRAYS) if k not in z.files]
                if missing:
                    raise RunFileError(
                        f"{path} is not a hybridnn trajectory (no {', '.join(missing)}); {expected}"
                    )
                meta = json.loads(str(z["meta"]))
                arrays = {k: z[k] for k in ARRAYS}
                diagnostics = {k[len(_DIAG) :]: z[k] for k in z.files if k.startswith(_DIAG)}
        except RunFileError:
            raise
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
            # numpy's own messages would suggest allow_pickle=True: never do that here.
            raise RunFileError(f"{path} is not a hybridnn trajectory; {expected}") from exc
        return cls(**arrays, diagnostics=diagnostics, meta=meta)
