"""The workpiece as a solid: the extent behind each kind of surface, that no link may enter.

The contact (Eq. 5) needs only the surface the tool presses; the arm's other links need
the solid behind it. Each kind of surface has one:

- a plane: a table (or a wall), a box of ``size`` along its two axes and ``thickness``
  behind the surface (along the normal), its top face centred at ``center`` (default: the
  plane point nearest the middle of the desired path). The box's first axis is world x
  projected on the plane (world y for a normal along x), as
  [`tool_axis_rotation`][hybridnn.model.rotations.tool_axis_rotation] takes it;
- several planes: one box each (``size``, ``thickness`` and ``center`` per plane or for all);
- a sphere, the tool outside it: the ball itself;
- a cylinder, the tool outside it: a pipe of ``length`` centred at its ``point``;
- a height map: its grid's cells, from their heights down to ``thickness`` below the
  lowest one (piecewise-linear between the grid points; the contact's bicubic spline
  differs from it by much less than a link's clearance);
- a sphere or cylinder pressed from inside (a bowl, a bore), an implicit surface: no solid
  is known (the arm reaches in through an opening the surface does not describe); a
  surface of one's own may give one with a ``workpiece()`` method returning a
  [`Workpiece`][].

Each solid is a coal shape (the collision library Pinocchio ships) at a placement, and a
JSON-able description that the viewer draws (the extent that is checked).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import numpy.typing as npt

from hybridnn._checks import positive, vector
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.curved import CurvedSurface, Cylinder, Sphere
from hybridnn.model.heightmap import HeightMap
from hybridnn.model.rotations import tool_axis_rotation
from hybridnn.model.surface import PlaneSurface
from hybridnn.model.surface_io import curved_from_dict

#: A plane's table: its sides [m] along its two axes, and its thickness behind the surface
#: (a height map's: below its lowest point) [m].
TABLE_SIZE = (0.6, 0.6)
THICKNESS = 0.05
#: A pipe's length along its axis [m], centred at its point.
PIPE_LENGTH = 1.0
#: The kinds of solid.
SOLID_KINDS = ("box", "sphere", "cylinder", "heightfield")
#: A path point may leave a solid's top face by this much (the contact's depth) [m].
_EDGE_TOLERANCE = 1e-3


@dataclass(frozen=True)
class Solid:
    """One piece of a workpiece: a shape at a placement.

    Attributes:
        name: What a message calls it (``"the table"``, ``"the wall (plane 2)"``, ...).
        kind: One of [`SOLID_KINDS`][].
        dims: ``box``: its sides ``(sx, sy, thickness)``, the last along the normal;
            ``sphere``: ``(radius,)``; ``cylinder``: ``(radius, length)`` along its z;
            ``heightfield``: ``(x extent, y extent, bottom z)`` [m].
        transform: The shape's frame in the world ``(4, 4)``: a box's centre and axes
            (z along the normal), a sphere's centre, a cylinder's centre (z along its
            axis), a height field's grid centre at z = 0.
        heights: A height field's grid ``(nx, ny)`` [m], ``heights[i, j]`` at the grid
            point ``i`` along x and ``j`` along y; None for the others.
    """

    name: str
    kind: str
    dims: tuple[float, ...]
    transform: np.ndarray
    heights: np.ndarray | None = None

    def shape(self) -> coal.CollisionGeometry:
        """The coal shape, in the frame of `transform`."""
        if self.kind == "box":
            return coal.Box(*self.dims)
        if self.kind == "sphere":
            return coal.Sphere(self.dims[0])
        if self.kind == "cylinder":
            return coal.Cylinder(self.dims[0], self.dims[1])
        assert self.heights is not None  # a height field (SOLID_KINDS)
        # coal's grid: x along the columns, y along the rows from +y/2 down to -y/2.
        return coal.HeightFieldOBBRSS(
            self.dims[0], self.dims[1], np.ascontiguousarray(self.heights.T[::-1]), self.dims[2]
        )

    def beyond(self, point: np.ndarray) -> float:
        """How far ``point`` lies beyond the solid's face the tool presses [m] (0: on it).

        A box's top face and a pipe's length bound where the tool can press; a sphere
        and a height map (its grid is checked with its path) have no edge here.
        """
        R, c = self.transform[:3, :3], self.transform[:3, 3]
        local = R.T @ (np.resize(np.asarray(point, dtype=float), 3) - c)
        if self.kind == "box":
            return max(abs(local[0]) - self.dims[0] / 2, abs(local[1]) - self.dims[1] / 2, 0.0)
        if self.kind == "cylinder":
            return max(abs(local[2]) - self.dims[1] / 2, 0.0)
        return 0.0

    def depth(self, points: npt.ArrayLike) -> np.ndarray:
        """How deep each point ``(k, 3)`` is inside the solid, below the face the tool presses [m].

        A box's (a table's) depth below its top face, within its sides and thickness; a ball's
        and a pipe's below their surface (a pipe within its length); a height field's below
        its heights (bilinear between the grid's points), over its grid and above its bottom.
        Negative or ``-inf``: outside.
        """
        R, c = self.transform[:3, :3], self.transform[:3, 3]
        local = (np.asarray(points, dtype=float).reshape(-1, 3) - c) @ R
        x, y, z = local.T
        if self.kind == "box":
            sx, sy, th = self.dims
            inside = (np.abs(x) <= sx / 2) & (np.abs(y) <= sy / 2) & (np.abs(z) <= th / 2)
            return np.where(inside, z + th / 2, -np.inf)  # z along the normal, into the box
        if self.kind == "sphere":
            return self.dims[0] - np.linalg.norm(local, axis=1)
        if self.kind == "cylinder":
            radius, length = self.dims
            return np.where(np.abs(z) <= length / 2, radius - np.hypot(x, y), -np.inf)
        assert self.heights is not None  # a height field (SOLID_KINDS)
        ext_x, ext_y, bottom = self.dims
        h = self.heights
        u = (x + ext_x / 2) / ext_x * (h.shape[0] - 1)
        v = (y + ext_y / 2) / ext_y * (h.shape[1] - 1)
        over = (u >= 0) & (u <= h.shape[0] - 1) & (v >= 0) & (v <= h.shape[1] - 1) & (z >= bottom)
        i = np.clip(np.floor(u).astype(int), 0, h.shape[0] - 2)
        j = np.clip(np.floor(v).astype(int), 0, h.shape[1] - 2)
        a, b = np.clip(u - i, 0, 1), np.clip(v - j, 0, 1)
        top = (
            h[i, j] * (1 - a) * (1 - b)
            + h[i + 1, j] * a * (1 - b)
            + h[i, j + 1] * (1 - a) * b
            + h[i + 1, j + 1] * a * b
        )
        return np.where(over, top - z, -np.inf)

    def describe(self) -> str:
        """The solid and its size, for a message."""
        if self.kind == "box":
            sx, sy, th = self.dims
            return f"{self.name} ({sx:g} x {sy:g} m, {th:g} m thick)"
        if self.kind == "sphere":
            return f"{self.name} (radius {self.dims[0]:g} m)"
        if self.kind == "cylinder":
            return f"{self.name} (radius {self.dims[0]:g} m, {self.dims[1]:g} m long)"
        return f"{self.name} ({self.dims[0]:g} x {self.dims[1]:g} m grid)"

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description."""
        out: dict[str, Any] = {
            "name": self.name,
            "kind": self.kind,
            "dims": list(self.dims),
            "transform": self.transform.tolist(),
        }
        if self.heights is not None:
            out["heights"] = self.heights.tolist()
        return out

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Solid:
        """The solid `to_dict` described."""
        heights = d.get("heights")
        return cls(
            str(d["name"]),
            str(d["kind"]),
            tuple(float(x) for x in d["dims"]),
            np.asarray(d["transform"], dtype=float),
            None if heights is None else np.asarray(heights, dtype=float),
        )


@dataclass(frozen=True)
class Workpiece:
    """The solids behind a surface (none: not known, see the module docstring).

    Attributes:
        solids: The pieces.
        note: Why there is no solid, for a surface without one (empty otherwise).
    """

    solids: tuple[Solid, ...]
    note: str = ""

    def describe(self) -> str:
        """The solids and their sizes, for a message."""
        return "; ".join(s.describe() for s in self.solids) or self.note

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description (what a run stores and the viewer draws)."""
        return {"solids": [s.to_dict() for s in self.solids], "note": self.note}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Workpiece:
        """The workpiece `to_dict` described."""
        return cls(tuple(Solid.from_dict(s) for s in d.get("solids", ())), d.get("note", ""))


def _frame(R: np.ndarray, origin: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, origin
    return T


def _per_plane(value: Any, p: int, size: int, name: str) -> list[np.ndarray]:
    """One value per plane: ``value`` itself for all, or a list of ``p`` of them."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == (0 if size == 1 else 1):
        arr = np.broadcast_to(arr, (p, *arr.shape))
    if arr.shape[0] != p or arr.reshape(p, -1).shape[1] != size:
        raise ConfigurationError(
            f"{name}: one {'value' if size == 1 else f'{size}-vector'} for all planes or "
            f"one per plane ({p}), got {np.shape(value)}",
            param=name,
        )
    return [row.reshape(size) for row in arr]


def _plane_name(normal: np.ndarray, i: int, p: int) -> str:
    kind = "table" if abs(normal[2]) > 0.9 else "wall" if abs(normal[2]) < 0.1 else "plane"
    return f"the {kind}" + (f" (plane {i + 1})" if p > 1 else "")


def table_solids(
    planes: Sequence[PlaneSurface],
    size: npt.ArrayLike,
    thickness: npt.ArrayLike,
    center: npt.ArrayLike | None,
    middle: np.ndarray | None,
) -> tuple[Solid, ...]:
    """The boxes behind planes: ``size`` (2,), ``thickness``, ``center`` (3,), each per plane.

    ``center`` None: each plane's point nearest ``middle`` (the middle of the path), or
    its own point without a path.

    Raises:
        ConfigurationError: for a size or thickness that is not positive, or lists whose
            length is not the number of planes.
    """
    p = len(planes)
    sizes = _per_plane(size, p, 2, "size")
    thick = _per_plane(thickness, p, 1, "thickness")
    centers = None if center is None else _per_plane(np.asarray(center, float), p, 3, "center")
    out = []
    for i, plane in enumerate(planes):
        sx = positive(float(sizes[i][0]), "size")
        sy = positive(float(sizes[i][1]), "size")
        th = positive(float(thick[i][0]), "thickness")
        if centers is not None:
            top = plane.project(vector(centers[i], 3, "center"))
        else:
            top = plane.point if middle is None else plane.project(middle)
        R = tool_axis_rotation(plane.normal)
        T = _frame(R, top + 0.5 * th * plane.normal)  # behind the surface
        out.append(Solid(_plane_name(plane.normal, i, p), "box", (sx, sy, th), T))
    return tuple(out)


def _pipe(surface: Cylinder, length: float) -> Solid:
    R = tool_axis_rotation(surface.axis)  # z along the axis
    T = _frame(R, surface.point)
    return Solid("the pipe", "cylinder", (surface.radius, positive(length, "length")), T)


def _height_field(surface: HeightMap, thickness: float) -> Solid:
    h = surface.heights
    nx, ny = h.shape
    ext_x, ext_y = surface.cell * (nx - 1), surface.cell * (ny - 1)
    bottom = float(h.min()) - positive(thickness, "thickness")
    centre = np.array([surface.origin[0] + ext_x / 2, surface.origin[1] + ext_y / 2, 0.0])
    return Solid(
        "the height map", "heightfield", (ext_x, ext_y, bottom), _frame(np.eye(3), centre), h
    )


def _middle(path: npt.ArrayLike | None) -> np.ndarray | None:
    """The middle of a path's bounding box ``(3,)`` [m] (None without a path)."""
    if path is None or not np.size(path):
        return None
    pts = np.atleast_2d(np.asarray(path, dtype=float))
    pts = np.c_[pts, np.zeros((len(pts), 3 - pts.shape[1]))] if pts.shape[1] < 3 else pts
    return 0.5 * (pts.min(axis=0) + pts.max(axis=0))


def workpiece_of(
    surface: Any,
    *,
    size: npt.ArrayLike = TABLE_SIZE,
    thickness: npt.ArrayLike = THICKNESS,
    length: float = PIPE_LENGTH,
    center: npt.ArrayLike | None = None,
    path: npt.ArrayLike | None = None,
) -> Workpiece:
    """The solid behind ``surface`` (see the module docstring for each kind).

    Args:
        surface: A plane, planes, a sphere, a cylinder, a height map, or a surface with a
            ``workpiece()`` method of its own.
        size: A plane's table sides ``(2,)`` [m], or one per plane ``(p, 2)``.
        thickness: A table's thickness behind its surface [m] (one per plane, or one);
            a height map's below its lowest point.
        length: A pipe's length [m].
        center: Where a table's top face is centred ``(3,)`` (one per plane, or one),
            projected on its plane; None: under the middle of ``path``.
        path: Points of the desired path ``(N, 2 or 3)`` [m], for the default centre.

    Raises:
        ConfigurationError: for a size, thickness or length that is not positive, or
            per-plane lists of the wrong length.
    """
    own = getattr(surface, "workpiece", None)
    if callable(own):
        return own()  # type: ignore[no-any-return]
    if isinstance(surface, Sphere | Cylinder) and surface.side == "inside":
        kind = type(surface).__name__.lower()
        return Workpiece((), f"a {kind} pressed from inside: its solid is not known")
    if isinstance(surface, Sphere):
        T = _frame(np.eye(3), surface.center)
        return Workpiece((Solid("the sphere", "sphere", (surface.radius,), T),))
    if isinstance(surface, Cylinder):
        return Workpiece((_pipe(surface, length),))
    if isinstance(surface, HeightMap):
        return Workpiece((_height_field(surface, float(np.asarray(thickness).ravel()[0])),))
    if isinstance(surface, CurvedSurface) or not hasattr(surface, "planes"):
        return Workpiece((), f"a {type(surface).__name__}: its solid is not known")
    return Workpiece(table_solids(surface.planes, size, thickness, center, _middle(path)))


def path_off_workpiece(
    workpiece: Workpiece, times: np.ndarray, points: np.ndarray
) -> tuple[float, float, Solid] | None:
    """The first path point beyond a solid's face: ``(t, how far [m], solid)``, or None.

    A point is on a box's top face (or within a pipe's length) within the contact's depth
    ``_EDGE_TOLERANCE``; a table the tool slides off is a table too small, or misplaced.
    """
    for solid in workpiece.solids:
        for t, x in zip(times, points, strict=True):
            off = solid.beyond(x)
            if off > _EDGE_TOLERANCE:
                return float(t), off, solid
    return None


def run_workpiece(
    surface: dict[str, Any], stored: dict[str, Any] | None, path: npt.ArrayLike | None = None
) -> Workpiece:
    """The workpiece of a saved run: the one it stored, else the default of its surface.

    Args:
        surface: The run's ``meta["surface"]`` (a surface's ``to_dict``).
        stored: The run's ``meta["workpiece"]`` (what a scenario checked), or None (a
            run outside a scenario, or saved before): then the solid a scenario with the
            default keys has, centred under ``path``.
        path: The run's desired path ``(N, 2 or 3)`` [m].
    """
    if stored is not None:
        return Workpiece.from_dict(stored)
    curved = curved_from_dict(surface)
    if curved is not None:
        return workpiece_of(curved, path=path)
    kind = surface.get("type")
    if kind not in ("plane", "planes"):
        return Workpiece((), f"a {kind} surface: its solid is not known")
    rows = surface["planes"] if kind == "planes" else [surface]
    planes = [PlaneSurface(r["point"], r["normal"], r.get("stiffness", 1.0)) for r in rows]
    return Workpiece(table_solids(planes, TABLE_SIZE, THICKNESS, None, _middle(path)))
