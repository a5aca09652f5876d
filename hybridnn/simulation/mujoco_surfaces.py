"""The surface as MuJoCo geoms: planes, a sphere, a cylinder, a height field.

The tool is a small sphere of radius ``r`` at the tool point, so each geom is the surface
moved by ``r`` into its solid: MuJoCo's penetration is then the tool point's depth. For a
plane that is a shift along its normal; for a sphere or a cylinder (the tool outside) the
radius less ``r``; for a height map, the offset surface ``p(u) + r n(u)`` sampled on a
fine grid (``HFIELD_CELL``) and stored as MuJoCo's height field (piecewise linear between
its samples, where the library's map is bicubic). A sphere or a cylinder with the tool
inside, and an implicit surface, have no MuJoCo geom here: they are refused.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from scipy.interpolate import griddata

from hybridnn.exceptions import ConfigurationError
from hybridnn.model.curved import CurvedSurface, Cylinder, Sphere
from hybridnn.model.heightmap import HeightMap
from hybridnn.model.surface import Surface

#: The height field's sample spacing [m].
HFIELD_CELL = 1e-3
#: Half the length of a cylinder's geom [m] (MuJoCo's cylinders are finite).
CYLINDER_HALF_LENGTH = 2.0


def _quat_z_to(axis: np.ndarray) -> list[float]:
    """MuJoCo's ``(w, x, y, z)`` of a rotation taking z onto ``axis``."""
    q = pin.Quaternion(pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis))
    return [q.w, q.x, q.y, q.z]


def add_surface(mj: Any, spec: Any, surface: Surface, radius: float) -> list[Any]:
    """The surface's geoms in ``spec``'s world body, named ``hybridnn_surface_i``.

    Raises:
        ConfigurationError: for a surface MuJoCo has no geom for here.
    """
    if not isinstance(surface, CurvedSurface):
        return [_plane(mj, spec, i, pl, radius) for i, pl in enumerate(surface.planes)]
    if isinstance(surface, Sphere | Cylinder) and surface.side != "outside":
        raise ConfigurationError(
            f"the mujoco plant has no {type(surface).__name__.lower()} with the tool inside "
            '(its geoms are solid): use side = "outside" or the built-in plant',
            param="side",
        )
    geom = spec.worldbody.add_geom()
    geom.name = "hybridnn_surface_0"
    if isinstance(surface, Sphere):
        geom.type = mj.mjtGeom.mjGEOM_SPHERE
        geom.size = [surface.radius - radius, 0.0, 0.0]
        geom.pos = surface.center
    elif isinstance(surface, Cylinder):
        geom.type = mj.mjtGeom.mjGEOM_CYLINDER
        geom.size = [surface.radius - radius, CYLINDER_HALF_LENGTH, 0.0]
        geom.pos = surface.point
        geom.quat = _quat_z_to(surface.axis)
    elif isinstance(surface, HeightMap):
        _height_field(mj, spec, geom, surface, radius)
    else:
        raise ConfigurationError(
            f"the mujoco plant has no geom for a {type(surface).__name__}: use the built-in plant",
            param="type",
        )
    return [geom]


def _plane(mj: Any, spec: Any, i: int, pl: Any, radius: float) -> Any:
    plane = spec.worldbody.add_geom()
    plane.type = mj.mjtGeom.mjGEOM_PLANE
    plane.size = [0.0, 0.0, 1.0]
    plane.name = f"hybridnn_surface_{i}"
    # The plane's z axis is -n (out of the solid), shifted by the sphere's radius.
    plane.pos = pl.point + radius * pl.normal
    plane.quat = _quat_z_to(-pl.normal)
    return plane


def _height_field(mj: Any, spec: Any, geom: Any, surface: HeightMap, radius: float) -> None:
    """The offset surface as MuJoCo's height field (rows along y, columns along x)."""
    nx, ny = surface.heights.shape
    x0, y0 = surface.origin
    x1, y1 = x0 + surface.cell * (nx - 1), y0 + surface.cell * (ny - 1)
    # The offset points p(u) + r n(u) of a grid of u, then their heights on a regular grid.
    us = np.array(
        [[x, y] for x in np.linspace(x0, x1, 4 * nx) for y in np.linspace(y0, y1, 4 * ny)]
    )
    shifted = []
    for u in us:
        p = surface.surface_point(u)
        shifted.append(p + radius * surface.geometry(p)[1])
    pts = np.array(shifted)
    cols, rows = int(round((x1 - x0) / HFIELD_CELL)) + 1, int(round((y1 - y0) / HFIELD_CELL)) + 1
    X, Y = np.meshgrid(np.linspace(x0, x1, cols), np.linspace(y0, y1, rows))  # [row, col]
    Z = griddata(pts[:, :2], pts[:, 2], (X, Y), method="cubic")
    Z = np.where(np.isfinite(Z), Z, griddata(pts[:, :2], pts[:, 2], (X, Y), method="nearest"))
    base, top = float(Z.min()), float(Z.max())
    span = max(top - base, 1e-6)
    field = spec.add_hfield()
    field.name = "hybridnn_heights"
    field.nrow, field.ncol = rows, cols
    field.size = [(x1 - x0) / 2, (y1 - y0) / 2, span, 0.05]
    field.userdata = ((Z - base) / span).ravel().tolist()
    geom.type = mj.mjtGeom.mjGEOM_HFIELD
    geom.hfieldname = "hybridnn_heights"
    geom.pos = [(x0 + x1) / 2, (y0 + y1) / 2, base]


def contact_normals(surface: Surface, position: np.ndarray) -> np.ndarray:
    """The contact's normals at the tool ``(p, 3)``: a curved surface's where it is."""
    if isinstance(surface, CurvedSurface):
        return surface.normal_at(position)[None, :]
    return surface.normals


def calibration_shift(surface: Surface, i: int, tool: np.ndarray, depth: float) -> np.ndarray:
    """How far to move geom ``i`` so that the tool is ``depth`` in along the normal."""
    if isinstance(surface, CurvedSurface):
        n = surface.tangent().normal
        return tool - depth * n - surface.anchor
    pl = surface.planes[i]
    return tool - depth * pl.normal - pl.point
