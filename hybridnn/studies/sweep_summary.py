"""A sweep's summary: the pass rate and the error percentiles of its runs."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from hybridnn.reports.plots import BOUNDED


def summarize(rows: Iterable[dict[str, Any]], tolerance: float = 0.01) -> dict[str, Any]:
    """Fractions bounded and within tolerance, and error percentiles.

    A run is *bounded* when it finished without leaving its safety limits (``ok`` or
    ``off-target``), and *within tolerance* when its force error RMS is at most
    ``tolerance`` times the mean desired force.
    """
    rows = list(rows)
    n = len(rows)
    ok = [r for r in rows if r.get("status") in BOUNDED]
    within = [
        r
        for r in ok
        if r["force_error_rms"] <= tolerance * max(r.get("force_desired_mean", 0), 1e-12)
    ]

    def pct(key: str) -> dict[str, float]:
        vals = np.array([r[key] for r in ok if r.get(key) is not None], dtype=float)
        if not vals.size:
            return {}
        qs = np.percentile(vals, [0, 50, 90, 99, 100])
        return dict(zip(["min", "p50", "p90", "p99", "max"], map(float, qs), strict=True))

    return {
        "runs": n,
        "bounded": len(ok),
        "bounded_fraction": len(ok) / n if n else float("nan"),
        "within_tolerance": len(within),
        "within_fraction": len(within) / n if n else float("nan"),
        "tolerance": tolerance,
        "force_error_rms": pct("force_error_rms"),
        "position_error_rms": pct("position_error_rms"),
        "torque_peak": pct("torque_peak"),
        "failures": [
            {"seed": r["seed"], "reason": r.get("reason", "")}
            for r in rows
            if r.get("status") not in BOUNDED
        ],
    }


def summary_markdown(summary: dict[str, Any]) -> str:
    """The sweep table."""
    s = summary
    lines = [
        f"runs: {s['runs']}; bounded: {s['bounded']} ({100 * s['bounded_fraction']:.1f} %); "
        f"force error RMS within {100 * s['tolerance']:g} % of Fd: {s['within_tolerance']} "
        f"({100 * s['within_fraction']:.1f} %)",
        "",
        "| quantity | min | median | p90 | p99 | max |",
        "|---|---|---|---|---|---|",
    ]
    for key, label, scale in (
        ("force_error_rms", "force error RMS [N]", 1.0),
        ("position_error_rms", "position error RMS [mm]", 1e3),
        ("torque_peak", "torque peak [N m]", 1.0),
    ):
        d = s[key]
        if d:
            cells = " | ".join(f"{scale * d[k]:.3g}" for k in ("min", "p50", "p90", "p99", "max"))
            lines.append(f"| {label} | {cells} |")
    return "\n".join(lines) + "\n"
