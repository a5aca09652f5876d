"""The contact and the desired force of a scenario: one plane, or several with one force each."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from hybridnn.control.references import ForceProfiles, Sinusoid
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.surface import Planes, PlaneSurface, Surface
from hybridnn.scenarios.keys import constructor_kwargs
from hybridnn.scenarios.registry import SURFACES
from hybridnn.scenarios.scenario import Scenario, blame

if TYPE_CHECKING:
    from hybridnn.scenarios.config import SurfaceSection


def _nested(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and isinstance(value[0], list)


def scenario_surface(scenario: Scenario) -> Surface:
    """``[surface]``: built by the surface registered under its ``type``.

    Raises:
        ScenarioError: naming the key of a value of the wrong kind or length.
    """
    with blame(scenario, "surface"):
        return SURFACES.builder(scenario.surface.type)(scenario.surface)


def plane(s: SurfaceSection) -> PlaneSurface:
    """``type = "plane"``: one compliant plane (Eq. 5)."""
    for k in ("point", "normal"):
        if _nested(getattr(s, k)):
            raise ConfigurationError('a list of planes needs type = "planes"', param=k)
    if isinstance(s.stiffness, list):
        raise ConfigurationError(
            'one plane has one stiffness (or type = "planes")', param="stiffness"
        )
    return PlaneSurface(s.point, s.normal, s.stiffness)


def planes(s: SurfaceSection) -> Planes:
    """``type = "planes"``: one normal per plane; a point and a stiffness per plane or for all."""
    normals = s.normal if _nested(s.normal) else [s.normal]
    p = len(normals)
    points = s.point if _nested(s.point) else [s.point] * p
    stiff = s.stiffness if isinstance(s.stiffness, list) else [s.stiffness] * p
    for k, values in (("point", points), ("stiffness", stiff)):
        if len(values) != p:
            raise ConfigurationError(
                f"{len(values)} values for {p} planes (one per normal, or one for all)", param=k
            )
    return Planes([PlaneSurface(pt, n, k) for pt, n, k in zip(points, normals, stiff, strict=True)])


def scenario_force(scenario: Scenario, p: int) -> Sinusoid | ForceProfiles:
    """``[force]``: one profile, or one per force direction (``p`` of them).

    Raises:
        ScenarioError: for a list whose length is not ``p``.
    """
    values = constructor_kwargs(scenario.force)  # by Sinusoid's parameter names
    with blame(scenario, "force"):
        for param, v in values.items():
            if isinstance(v, list) and len(v) != p:
                raise ConfigurationError(
                    f"{len(v)} values for {p} force direction(s): one per plane, or a number",
                    param=param,
                )
        if p == 1 and not any(isinstance(v, list) for v in values.values()):
            return Sinusoid(**values)

        def at(v: float | list[float], i: int) -> float:
            return float(v[i] if isinstance(v, list) else v)

        return ForceProfiles(
            [Sinusoid(**{param: at(v, i) for param, v in values.items()}) for i in range(p)]
        )


def mean_normal(surface: Surface) -> np.ndarray:
    """The unit mean of the normals: the tool's axis at a corner, its approach direction."""
    n = surface.normals.sum(axis=0)
    return n / np.linalg.norm(n)
