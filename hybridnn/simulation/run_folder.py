"""A run's folder: ``trajectory.npz``, ``metrics.json`` and, with a network, ``weights.json``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from hybridnn.exceptions import ConfigurationError, RunFileError
from hybridnn.files import atomic_write_text
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.trajectory import Trajectory


def write_run(traj: Trajectory, out_dir: Path, window_start: float | None = None) -> dict[str, Any]:
    """Write ``trajectory.npz``, ``metrics.json`` and what it learned; return the metrics.

    ``weights.json`` holds the network's final weights (``meta["learned"]``), where the
    controller had one, for a later run to start from ([`read_learned`][]).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    traj.save(out_dir / "trajectory.npz")
    if traj.meta.get("learned"):
        atomic_write_text(out_dir / WEIGHTS, json.dumps(traj.meta["learned"]) + "\n")
    metrics = compute_metrics(traj, window_start=window_start)
    atomic_write_text(out_dir / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    return metrics


#: The file of a run's learned weights.
WEIGHTS = "weights.json"


def read_learned(path: str | Path, joint_names: list[str] | None = None) -> dict[str, Any]:
    """What a run learned: from its folder, its ``weights.json`` or its ``trajectory.npz``.

    Args:
        path: The run folder or one of its files.
        joint_names: The arm to start: weights learned on another arm are refused.

    Raises:
        RunFileError: for a missing or unreadable file, or a run that learned nothing.
        ConfigurationError: naming the joints, for weights learned on another arm.
    """
    path = Path(path)
    if path.is_dir():
        path = path / WEIGHTS
    if path.suffix == ".npz":
        learned = Trajectory.load(path).meta.get("learned") or {}
    elif path.is_file():
        try:
            learned = json.loads(path.read_text())
        except (ValueError, UnicodeDecodeError) as exc:
            raise RunFileError(f"{path} is not a weights file: {exc}") from exc
    else:
        raise RunFileError(f"no learned weights at {path} (a run folder, weights.json or .npz)")
    if not isinstance(learned, dict) or "W" not in learned or "V" not in learned:
        raise RunFileError(f"{path} holds no network weights (a run without a network?)")
    theirs = learned.get("joint_names")
    if joint_names is not None and theirs is not None and list(theirs) != list(joint_names):
        raise ConfigurationError(
            f"the weights of {path} were learned on an arm with joints {theirs}, not "
            f"{list(joint_names)}",
            param="weights",
        )
    return learned
