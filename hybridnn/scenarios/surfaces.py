"""The contact and the desired force of a scenario: one plane, or several with one force each."""

from __future__ import annotations

from typing import Any

import numpy as np

from hybridnn.control.references import ForceProfiles, Sinusoid
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.surface import Planes, PlaneSurface
from hybridnn.scenarios.schema import Scenario, blame

#: The ``[force]`` keys that may give one value per force direction, by constructor name.
_FORCE_KEYS = {"desired": "mean", "amplitude": "amplitude", "omega": "omega", "phase": "phase"}


def _nested(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and isinstance(value[0], list)


def scenario_surface(scenario: Scenario) -> PlaneSurface | Planes:
    """``[surface]``: a plane, or ``type = "planes"`` with one normal per plane.

    Raises:
        ScenarioError: naming the key of a value of the wrong kind or length.
    """
    s = scenario["surface"]
    with blame(scenario, "surface"):
        if s["type"] == "plane":
            for k in ("point", "normal"):
                if _nested(s[k]):
                    raise ConfigurationError('a list of planes needs type = "planes"', param=k)
            if isinstance(s["stiffness"], list):
                raise ConfigurationError(
                    'one plane has one stiffness (or type = "planes")', param="stiffness"
                )
            return PlaneSurface(s["point"], s["normal"], s["stiffness"])
        normals = s["normal"] if _nested(s["normal"]) else [s["normal"]]
        p = len(normals)
        points = s["point"] if _nested(s["point"]) else [s["point"]] * p
        stiff = s["stiffness"] if isinstance(s["stiffness"], list) else [s["stiffness"]] * p
        for k, values in (("point", points), ("stiffness", stiff)):
            if len(values) != p:
                raise ConfigurationError(
                    f"{len(values)} values for {p} planes (one per normal, or one for all)",
                    param=k,
                )
        return Planes(
            [PlaneSurface(pt, n, k) for pt, n, k in zip(points, normals, stiff, strict=True)]
        )


def scenario_force(scenario: Scenario, p: int) -> Sinusoid | ForceProfiles:
    """``[force]``: one profile, or one per force direction (``p`` of them).

    Raises:
        ScenarioError: for a list whose length is not ``p``.
    """
    f = scenario["force"]
    with blame(scenario, "force"):
        for k, param in _FORCE_KEYS.items():
            if isinstance(f[k], list) and len(f[k]) != p:
                raise ConfigurationError(
                    f"{len(f[k])} values for {p} force direction(s): one per plane, or a number",
                    param=param,
                )
        if p == 1 and not any(isinstance(f[k], list) for k in _FORCE_KEYS):
            return Sinusoid(**{param: f[k] for k, param in _FORCE_KEYS.items()})

        def at(k: str, i: int) -> float:
            return float(f[k][i] if isinstance(f[k], list) else f[k])

        return ForceProfiles(
            [Sinusoid(**{param: at(k, i) for k, param in _FORCE_KEYS.items()}) for i in range(p)]
        )


def mean_normal(surface: PlaneSurface | Planes) -> np.ndarray:
    """The unit mean of the normals: the tool's axis at a corner, its approach direction."""
    n = surface.normals.sum(axis=0)
    return n / np.linalg.norm(n)
