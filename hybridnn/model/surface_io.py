"""A curved surface back from its description (``to_dict``): for metrics and the viewer."""

from __future__ import annotations

from typing import Any

from hybridnn.model.curved import CurvedSurface, Cylinder, Sphere
from hybridnn.model.heightmap import HeightMap


def curved_from_dict(surface: dict[str, Any]) -> CurvedSurface | None:
    """The sphere, cylinder or height map a run's ``surface`` describes; None otherwise.

    None for planes, and for an implicit surface (a run keeps its function's name only).
    """
    kind, k = surface.get("type"), surface.get("stiffness", 1.0)
    anchor = surface.get("anchor")
    if kind == "sphere":
        return Sphere(surface["center"], surface["radius"], k, surface["side"], anchor)
    if kind == "cylinder":
        axis = (surface["point"], surface["axis"], surface["radius"])
        return Cylinder(*axis, k, surface["side"], anchor)
    if kind == "heightmap":
        return HeightMap(surface["heights"], surface["cell"], surface["origin"], k, anchor)
    return None
