"""Meshcat geometry of the workpiece: its solids as checked, or a surface without one.

Each solid of a run's workpiece ([`hybridnn.model.workpiece`][hybridnn.model.workpiece]) is
drawn at the size the links were checked against: a table as its box (``size`` by
``thickness``), a sphere whole, a pipe of its ``length``, a height map as its grid's
triangles over a box down to its bottom. A surface without a solid (a bowl, a bore, an
implicit surface) is drawn as the surface itself.
"""

from __future__ import annotations

from typing import Any

import meshcat.geometry as mg
import numpy as np

from hybridnn.model.curved import CurvedSurface, Cylinder, Sphere
from hybridnn.model.heightmap import HeightMap
from hybridnn.model.rotations import tool_axis_rotation
from hybridnn.model.workpiece import Solid

#: meshcat's cylinder lies along its y axis: this turns its y onto a frame's z.
_Y_TO_Z = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def solid_geometry(solid: Solid) -> list[tuple[Any, np.ndarray, bool]]:
    """The meshcat pieces of a solid: ``(geometry, transform, coloured by height)``."""
    T = solid.transform.copy()
    if solid.kind == "box":
        return [(mg.Box(list(solid.dims)), T, False)]
    if solid.kind == "sphere":
        return [(mg.Sphere(solid.dims[0]), T, False)]
    if solid.kind == "cylinder":
        T[:3, :3] = T[:3, :3] @ _Y_TO_Z
        return [(mg.Cylinder(solid.dims[1], radius=solid.dims[0]), T, False)]
    assert solid.heights is not None  # a height field
    ext_x, ext_y, bottom = solid.dims
    low = float(solid.heights.min())
    corner = T[:2, 3] - 0.5 * np.array([ext_x, ext_y])
    cell = ext_x / (solid.heights.shape[0] - 1)
    base = np.eye(4)
    base[:3, 3] = [T[0, 3], T[1, 3], 0.5 * (bottom + low)]
    return [
        (_height_mesh(solid.heights, corner, cell), np.eye(4), True),
        (mg.Box([ext_x, ext_y, low - bottom]), base, False),
    ]


def curved_geometry(
    surface: CurvedSurface, points: np.ndarray, size: float
) -> tuple[Any, np.ndarray]:
    """A curved surface's meshcat geometry and its transform, sized to frame ``points``.

    For a surface without a solid: a sphere is drawn whole, a cylinder ``size`` long
    around the points, a height map as its grid's triangles; another surface (an
    implicit one) as a square of side ``size`` on its tangent plane at the anchor.
    """
    T = np.eye(4)
    centre = points.mean(axis=0) if len(points) else surface.anchor
    if isinstance(surface, Sphere):
        T[:3, 3] = surface.center
        return mg.Sphere(surface.radius), T
    if isinstance(surface, Cylinder):
        T[:3, :3] = tool_axis_rotation(surface.axis) @ _Y_TO_Z  # z onto the axis, then y
        e = surface.axis
        T[:3, 3] = surface.point + float(e @ (centre - surface.point)) * e
        return mg.Cylinder(size, radius=surface.radius), T
    if isinstance(surface, HeightMap):
        return _height_mesh(surface.heights, surface.origin, surface.cell), T
    plane = surface.local(centre)
    T[:3, :3] = tool_axis_rotation(plane.normal)
    T[:3, 3] = plane.point
    return mg.Box([size, size, 1e-3]), T


def curved_material(surface: CurvedSurface | None, color: int, by_height: bool = False) -> Any:
    """Translucent ``color``; a height map's own colours (by height) instead."""
    if by_height or isinstance(surface, HeightMap):
        return mg.MeshLambertMaterial(vertexColors=True, opacity=0.8, transparent=True)
    return mg.MeshLambertMaterial(color=color, opacity=0.45, transparent=True)


def _height_mesh(h: np.ndarray, origin: np.ndarray, cell: float) -> mg.TriangularMeshGeometry:
    """Two triangles per grid cell, at the grid's heights (``h[0, 0]`` at ``origin``)."""
    nx, ny = h.shape
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    x = origin[0] + cell * i
    y = origin[1] + cell * j
    vertices = np.c_[x.ravel(), y.ravel(), h.ravel()]
    k = (i[:-1, :-1] * ny + j[:-1, :-1]).ravel()
    faces = np.r_[np.c_[k, k + ny, k + 1], np.c_[k + 1, k + ny, k + ny + 1]]
    # Shaded by height (the mesh has no normals to light it): pale low, deep blue high.
    s = (h.ravel() - h.min()) / max(float(np.ptp(h)), 1e-9)
    low, high = np.array([0.62, 0.76, 1.0]), np.array([0.1, 0.25, 0.8])
    return mg.TriangularMeshGeometry(vertices, faces, color=low + s[:, None] * (high - low))
