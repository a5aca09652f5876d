"""Meshcat geometry of a curved surface: a sphere, a cylinder, a height map's mesh."""

from __future__ import annotations

from typing import Any

import meshcat.geometry as mg
import numpy as np

from hybridnn.model.curved import CurvedSurface, Cylinder, Sphere
from hybridnn.model.heightmap import HeightMap
from hybridnn.model.rotations import tool_axis_rotation


def curved_geometry(
    surface: CurvedSurface, points: np.ndarray, size: float
) -> tuple[Any, np.ndarray]:
    """The surface's meshcat geometry and its transform, sized to frame ``points``.

    A sphere is drawn whole, a cylinder ``size`` long around the points, a height map as
    its grid's triangles; another surface (an implicit one) as a square of side ``size``
    on its tangent plane at the anchor.
    """
    T = np.eye(4)
    centre = points.mean(axis=0) if len(points) else surface.anchor
    if isinstance(surface, Sphere):
        T[:3, 3] = surface.center
        return mg.Sphere(surface.radius), T
    if isinstance(surface, Cylinder):
        # meshcat's cylinder lies along its y axis: turn y onto the axis
        R = tool_axis_rotation(surface.axis)  # z onto the axis
        T[:3, :3] = R @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
        e = surface.axis
        T[:3, 3] = surface.point + float(e @ (centre - surface.point)) * e
        return mg.Cylinder(size, radius=surface.radius), T
    if isinstance(surface, HeightMap):
        return _height_mesh(surface), T
    plane = surface.local(centre)
    T[:3, :3] = tool_axis_rotation(plane.normal)
    T[:3, 3] = plane.point
    return mg.Box([size, size, 1e-3]), T


def curved_material(surface: CurvedSurface, color: int) -> Any:
    """Translucent ``color``; a height map's own colours (by height) instead."""
    if isinstance(surface, HeightMap):
        return mg.MeshLambertMaterial(vertexColors=True, opacity=0.8, transparent=True)
    return mg.MeshLambertMaterial(color=color, opacity=0.45, transparent=True)


def _height_mesh(surface: HeightMap) -> mg.TriangularMeshGeometry:
    """Two triangles per grid cell, at the grid's heights."""
    h = surface.heights
    nx, ny = h.shape
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    x = surface.origin[0] + surface.cell * i
    y = surface.origin[1] + surface.cell * j
    vertices = np.c_[x.ravel(), y.ravel(), h.ravel()]
    k = (i[:-1, :-1] * ny + j[:-1, :-1]).ravel()
    faces = np.r_[np.c_[k, k + ny, k + 1], np.c_[k + 1, k + ny, k + ny + 1]]
    # Shaded by height (the mesh has no normals to light it): pale low, deep blue high.
    s = (h.ravel() - h.min()) / max(float(np.ptp(h)), 1e-9)
    low, high = np.array([0.62, 0.76, 1.0]), np.array([0.1, 0.25, 0.8])
    return mg.TriangularMeshGeometry(vertices, faces, color=low + s[:, None] * (high - low))
