"""The contact and the desired force of a scenario: planes, or a curved surface, and the force."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from hybridnn.control.references import ForceProfiles, Sinusoid
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.curved import Cylinder, Sphere
from hybridnn.model.heightmap import HeightMap
from hybridnn.model.surface import Planes, PlaneSurface, Surface
from hybridnn.scenarios.keys import constructor_kwargs
from hybridnn.scenarios.registry import SURFACES
from hybridnn.scenarios.scenario import Scenario, blame

if TYPE_CHECKING:
    from hybridnn.scenarios.surface_keys import SurfaceSection


def _nested(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and isinstance(value[0], list)


def scenario_surface(scenario: Scenario) -> Surface:
    """``[surface]``: built by the surface registered under its ``type``.

    Raises:
        ScenarioError: naming the key of a value of the wrong kind or length.
    """
    section = scenario.surface
    if isinstance(section.heights, str):  # a file: relative to the scenario's folder
        path = (scenario.base_dir / section.heights).resolve()
        section = dataclasses.replace(section, heights=str(path))
    with blame(scenario, "surface"):
        return SURFACES.builder(section.type)(section)


def _keys(s: SurfaceSection, needed: tuple[str, ...], allowed: tuple[str, ...] = ()) -> None:
    """Refuse a missing key of this kind, and a key of another kind."""
    for k in needed:
        if getattr(s, k) is None:
            raise ConfigurationError(f"a {s.type} needs {k}", param=k)
    common = ("friction", "slip_speed", "clearance")
    for k in s.given_keys():
        if k not in (*needed, *allowed, *common):
            raise ConfigurationError(f"{k} is not a key of a {s.type}", param=k)


#: The keys of a plane's table (hybridnn.model.workpiece).
_TABLE_KEYS = ("center", "size", "thickness")


def plane(s: SurfaceSection) -> PlaneSurface:
    """``type = "plane"``: one compliant plane (Eq. 5)."""
    _keys(s, ("point", "normal"), _TABLE_KEYS)
    assert s.point is not None and s.normal is not None  # _keys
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
    _keys(s, ("point", "normal"), _TABLE_KEYS)
    assert s.point is not None and s.normal is not None  # _keys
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


def _one_stiffness(s: SurfaceSection) -> float:
    if isinstance(s.stiffness, list):
        raise ConfigurationError(f"a {s.type} has one stiffness", param="stiffness")
    return float(s.stiffness)


def sphere(s: SurfaceSection) -> Sphere:
    """``type = "sphere"``: a compliant sphere, the tool outside it or inside."""
    _keys(s, ("center", "radius"), ("side",))
    assert s.center is not None and s.radius is not None  # _keys
    if _nested(s.center):
        raise ConfigurationError("a sphere has one centre", param="center")
    return Sphere(s.center, s.radius, _one_stiffness(s), s.side)


def cylinder(s: SurfaceSection) -> Cylinder:
    """``type = "cylinder"``: a compliant cylinder (``point`` on its axis)."""
    _keys(s, ("point", "axis", "radius"), ("side", "length"))
    assert s.point is not None and s.axis is not None and s.radius is not None  # _keys
    if _nested(s.point):
        raise ConfigurationError("a cylinder's point is one point of its axis", param="point")
    return Cylinder(s.point, s.axis, s.radius, _one_stiffness(s), s.side)


def heightmap(s: SurfaceSection) -> HeightMap:
    """``type = "heightmap"``: ``z = h(x, y)`` from a file or a table, the tool above it."""
    _keys(s, ("heights", "cell"), ("origin", "scale", "thickness"))
    assert s.heights is not None and s.cell is not None  # _keys
    k = _one_stiffness(s)
    if isinstance(s.heights, str):
        return HeightMap.from_file(s.heights, s.cell, s.scale, origin=s.origin, stiffness=k)
    return HeightMap(s.scale * np.asarray(s.heights, dtype=float), s.cell, s.origin, k)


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
