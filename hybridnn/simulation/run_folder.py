"""A run's folder: ``trajectory.npz`` and ``metrics.json``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from hybridnn.files import atomic_write_text
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.trajectory import Trajectory


def write_run(traj: Trajectory, out_dir: Path, window_start: float | None = None) -> dict[str, Any]:
    """Write ``trajectory.npz`` and ``metrics.json`` of a run; return the metrics."""
    out_dir.mkdir(parents=True, exist_ok=True)
    traj.save(out_dir / "trajectory.npz")
    metrics = compute_metrics(traj, window_start=window_start)
    atomic_write_text(out_dir / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    return metrics
