"""A run's path in the surface's own coordinates, and its error split the way a user reads it.

[`surface_view`][] maps the tool's path and the desired one onto the surface: a plane seen
from above (a table: world x and y; a wall or a tilted plane: its horizontal and its
up-the-plane directions), a cylinder unrolled (the arc around its axis and the height
along it), a sphere unrolled about the path (the arc along its latitude circle and the arc
north), a height map from above. The coordinates come from the surface objects
themselves (their ``chart``, inverted here by damped Gauss-Newton from the previous sample,
and its rates for the metres per unit), shifted to start at the desired path's start.

[`path_errors`][] splits ``x - xd`` at each sample into the part along the desired path,
across it (in the surface), and along the surface normal (into the surface: the depth the
force needs, ``Fd / k``, plus the error), and gives the tool's orientation error: the angle
between the tool axis and the normal where it is (the run's ``tool_axis``, else the axis the
tool points along at its start).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from hybridnn.exceptions import HybridNNError
from hybridnn.model.curved import CurvedSurface
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface_io import curved_from_dict
from hybridnn.model.tool_axis import approach_axis, axis_of
from hybridnn.simulation.trajectory import Trajectory

#: The axes a surface's own coordinates are drawn along, by surface type.
COORDINATE_NAMES: dict[str, tuple[str, str]] = {
    "sphere": ("along its latitude circle", "north, along its meridian"),
    "cylinder": ("around its axis", "along its axis"),
    "heightmap": ("x (from above)", "y (from above)"),
    "table": ("x (from above)", "y (from above)"),
    "plane": ("along the plane, horizontal", "up the plane"),
    "line": ("x (the arm's plane)", "y (the arm's plane)"),
}
#: A desired path slower than this is at rest there [m/s]: its direction is the last one.
REST_SPEED = 1e-6
_GN_STEPS, _MAX_STEP = 30, 0.5
#: A view of a longer run takes every few samples, about this many in all.
VIEW_SAMPLES = 1000


@dataclass(frozen=True)
class SurfaceView:
    """The tool's path and the desired one in the surface's own coordinates.

    Attributes:
        kind: What the view is: a key of [`COORDINATE_NAMES`][].
        names: What the two axes are.
        actual: The tool's path ``(N, 2)`` [m], from the desired path's start.
        desired: The desired path ``(N, 2)`` [m].
    """

    kind: str
    names: tuple[str, str]
    actual: np.ndarray
    desired: np.ndarray


@dataclass(frozen=True)
class PathErrors:
    """``x - xd`` at each sample, split in the surface's frame [m], and the tool's tilt.

    Attributes:
        along: Along the desired path's direction (ahead of it: positive).
        across: Across it, in the surface (to its left, seen from the free side).
        normal: Along the normal into the surface, beyond the depth the desired force
            needs (``Fd / k``): positive deeper (a corner's: the length of that error).
        depth: The depth the desired force needs, ``Fd / k`` (one plane; None for several).
        orientation: The angle between the tool axis and the normal at the tool [rad]
            (None where the run's arm is unknown, or for a planar arm).
        moving: Whether the desired path moves at all (a hold has no direction: ``along``
            and ``across`` are then along the view's two axes).
        free: How many directions of the task are free of force (0 in a planar arm's
            corner: nothing is along or across).
    """

    along: np.ndarray
    across: np.ndarray
    normal: np.ndarray
    depth: np.ndarray | None
    orientation: np.ndarray | None
    moving: bool
    free: int


def _points(x: np.ndarray) -> np.ndarray:
    """Task positions as 3-D points (a planar arm's at z = 0)."""
    return np.c_[x, np.zeros((len(x), 3 - x.shape[1]))] if x.shape[1] < 3 else np.asarray(x)


def _normals(surface: dict[str, Any], curved: CurvedSurface | None, x: np.ndarray) -> np.ndarray:
    """The unit normal at each sample ``(N, 3)``: a curved surface's where the tool is."""
    if curved is not None:
        return np.array([curved.normal_at(p) for p in x])
    planes = surface["planes"] if surface.get("type") == "planes" else [surface]
    n = np.sum([np.asarray(pl["normal"], dtype=float) for pl in planes], axis=0)
    n = n / max(float(np.linalg.norm(n)), 1e-12)  # the planes' mean: a corner's bisector
    return np.tile(n, (len(x), 1))


def _plane_axes(normal: np.ndarray, planar: bool) -> tuple[str, np.ndarray, np.ndarray]:
    """A plane's view: its kind and two unit axes in it (from above where it is level)."""
    if planar:
        return "line", np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    if abs(normal[2]) > 0.9:  # a table (or a ceiling): seen from above
        e1 = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
        e1 /= np.linalg.norm(e1)
        e2 = np.array([0.0, 1.0, 0.0]) - normal[1] * normal - (e1[1] * e1)
        return "table", e1, e2 / np.linalg.norm(e2)
    up = np.array([0.0, 0.0, 1.0]) - normal[2] * normal
    up /= np.linalg.norm(up)
    return "plane", np.cross(normal, up), up  # horizontal, right-handed with the normal


def _invert_chart(
    curved: CurvedSurface, points: np.ndarray, seeds: np.ndarray | None = None
) -> np.ndarray:
    """The surface's coordinates of each point's foot ``(N, 2)``, continuous along the run.

    Damped Gauss-Newton on ``chart(u) = project(x)`` from ``seeds[k]`` (the desired path's
    coordinates at the same sample: the same turn of a periodic coordinate), else from the
    previous sample's ``u``, the first from the nearest of a coarse grid of coordinates
    where the chart turns as it does at ``u = 0``.
    """
    ticks = np.linspace(-3.0, 3.0, 13)
    handed = _handedness(curved, np.zeros(2))
    seeds0 = [np.array([a, b]) for a in ticks for b in ticks]
    grid = [g for g in seeds0 if _handedness(curved, g) == handed]
    foot0 = curved.project(points[0])
    u = min(grid, key=lambda g: float(np.linalg.norm(curved.surface_point(g) - foot0)))
    out = np.empty((len(points), 2))
    for k, p in enumerate(points):
        u = _foot_coordinates(curved, p, u if seeds is None else seeds[k])
        out[k] = u
    return out


def _handedness(curved: CurvedSurface, u: np.ndarray) -> bool:
    """Whether the chart's two rates at ``u`` turn the same way as the surface's normal.

    A chart that reaches a point twice (a sphere's latitude past the pole, its longitude
    turned half a turn) reaches it the other way round the second time: the first seed
    is taken where the chart turns as it does at ``u = 0``.
    """
    point, d1, _ = curved.chart(u)
    return bool(np.cross(d1[:, 0], d1[:, 1]) @ curved.normal_at(point) > 0.0)


def _foot_coordinates(curved: CurvedSurface, point: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The coordinates of ``point``'s foot on the surface, by Gauss-Newton from ``u``."""
    foot = curved.project(point)
    for _ in range(_GN_STEPS):
        s, d1, _ = curved.chart(u)
        r = foot - s
        if float(r @ r) < 1e-24:
            break
        A = d1.T @ d1  # Levenberg-Marquardt: a pole's longitude stays where it was
        step = np.linalg.solve(A + 1e-9 * (np.trace(A) + 1e-12) * np.eye(2), d1.T @ r)
        u = u + step * min(1.0, _MAX_STEP / max(float(np.linalg.norm(step)), 1e-300))
    return u


def surface_view(traj: Trajectory) -> SurfaceView:
    """The run's path and the desired one in the surface's own coordinates (the module's).

    At most about [`VIEW_SAMPLES`][] samples of each, evenly spread, the last one kept.
    """
    surface = traj.meta.get("surface") or {}
    curved = curved_from_dict(surface) if surface else None
    stride = max(1, -(-len(traj) // VIEW_SAMPLES))
    keep = np.unique(np.r_[np.arange(0, len(traj), stride), max(len(traj) - 1, 0)])
    x, xd = _points(traj.x)[keep], _points(traj.x_desired)[keep]
    kind = str(surface.get("type", "plane"))
    if curved is not None and kind in COORDINATE_NAMES:
        ud = _invert_chart(curved, xd)
        u = _invert_chart(curved, x, seeds=ud)  # each from the desired at its time
        centre = 0.5 * (ud.min(axis=0) + ud.max(axis=0))
        _, d1, _ = curved.chart(centre)
        scale = np.linalg.norm(d1, axis=0)  # metres per unit of each coordinate there
        order = [1, 0] if kind == "sphere" else [0, 1]  # a sphere's chart is (lat, lon)
        to_view = lambda v: ((v - ud[0]) * scale)[:, order]  # noqa: E731
        return SurfaceView(kind, COORDINATE_NAMES[kind], to_view(u), to_view(ud))
    normal = _normals(surface, None, xd[:1])[0] if surface else np.array([0.0, 0.0, -1.0])
    kind, e1, e2 = _plane_axes(normal, traj.x.shape[1] == 2)
    E = np.column_stack([e1, e2])
    return SurfaceView(kind, COORDINATE_NAMES[kind], (x - xd[0]) @ E, (xd - xd[0]) @ E)


def _directions(traj: Trajectory, normals: np.ndarray) -> tuple[np.ndarray, bool]:
    """The desired path's unit direction in the surface at each sample, and whether it moves.

    From the desired path's rate (its finite differences), made tangent to the surface; a
    sample where the path rests takes the nearest moving sample's direction.
    """
    xd = _points(traj.x_desired)
    rate = np.gradient(xd, traj.t, axis=0) if len(traj) > 1 else np.zeros_like(xd)
    rate = rate - np.sum(rate * normals, axis=1)[:, None] * normals
    speed = np.linalg.norm(rate, axis=1)
    moving = speed > REST_SPEED
    if not moving.any():
        return np.zeros_like(xd), False
    idx = np.flatnonzero(moving)
    nearest = idx[np.clip(np.searchsorted(idx, np.arange(len(xd))), 0, len(idx) - 1)]
    return rate[nearest] / speed[nearest][:, None], True


def _tool_tilt(
    traj: Trajectory, normals: np.ndarray, robot: RobotModel | None
) -> np.ndarray | None:
    """The angle between the tool axis and the normal at each sample [rad], None unknown."""
    spec = traj.meta.get("robot")
    if traj.x.shape[1] == 2 or not len(traj):
        return None
    if robot is None:
        if not spec:
            return None
        try:
            robot = RobotModel.from_spec(spec)
        except HybridNNError:  # an arm no longer loadable: no orientation
            return None
    if robot.nq != traj.q.shape[1]:
        return None
    name = traj.meta.get("tool_axis") or approach_axis(robot, traj.q[0])[0]
    model, data, frame = robot.model, robot.model.createData(), robot.frame_id
    axes = np.empty((len(traj), 3))
    for k, q in enumerate(traj.q):  # the frames' placements alone, no Jacobian
        pin.framesForwardKinematics(model, data, q)
        axes[k] = axis_of(data.oMf[frame].rotation, name)
    cosine = np.clip(np.sum(axes * normals, axis=1), -1.0, 1.0)
    return np.arccos(cosine)


def _normal_rows(
    surface: dict[str, Any], curved: CurvedSurface | None, x: np.ndarray
) -> np.ndarray:
    """Each plane's unit normal at each sample ``(N, p, 3)`` (a curved surface's at the tool)."""
    if curved is not None or surface.get("type") != "planes":
        return _normals(surface, curved, x)[:, None, :]
    N = np.array([np.asarray(pl["normal"], dtype=float) for pl in surface["planes"]])
    N = N / np.linalg.norm(N, axis=1)[:, None]
    return np.tile(N, (len(x), 1, 1))


def _depths(surface: dict[str, Any], force_desired: np.ndarray, p: int) -> np.ndarray:
    """The depth ``Fd_i / k_i`` [m] the desired force needs into each plane ``(N, p)``."""
    planes = surface.get("planes") if surface.get("type") == "planes" else [surface]
    k = np.array([float(pl.get("stiffness", np.inf)) for pl in planes or [{}]])
    fd = force_desired if force_desired.shape[1] == p else np.zeros((len(force_desired), p))
    return fd / np.resize(k, p)


def path_errors(
    traj: Trajectory, orientation: bool = True, robot: RobotModel | None = None
) -> PathErrors:
    """``x - xd`` split along and across the desired path and along the normal (the module's).

    With the surface's normals ``N`` at a sample (one, or a corner's two) and ``P`` the
    projector onto their span: ``normal`` is ``P e`` beyond the depth the desired force
    needs (``N d = Fd / k``), signed along a single normal (positive: deeper), its length
    for several; the rest ``e - P e`` (a planar arm's in its plane) is split along the
    desired path's direction ``t`` and across it (``t x n``: to the path's left seen from
    the free side), nothing left across where only one direction is free.

    ``orientation``: also the tool's tilt from the normal (its forward kinematics at every
    sample, of ``robot``: the run's arm, else rebuilt from the run's ``robot`` spec).
    """
    surface = traj.meta.get("surface") or {"normal": [0.0, 0.0, -1.0]}
    curved = curved_from_dict(surface)
    x, xd = _points(traj.x), _points(traj.x_desired)
    N = _normal_rows(surface, curved, x)  # (n, p, 3)
    e = x - xd
    G_inv = np.linalg.inv(np.einsum("kpi,kqi->kpq", N, N))  # (N N^T)^-1 per sample
    coef = np.einsum("kpq,kqi,ki->kp", G_inv, N, e)  # P e = N^T coef
    depth = _depths(surface, traj.force_desired, N.shape[1])
    beyond = np.einsum("kpi,kp->ki", N, coef - np.einsum("kpq,kq->kp", G_inv, depth))
    if N.shape[1] == 1:
        normal = np.sum(e * N[:, 0], axis=1) - depth[:, 0]
    else:
        normal = np.linalg.norm(beyond, axis=1)
    free = e - np.einsum("kpi,kp->ki", N, coef)
    planar = traj.x.shape[1] == 2
    if planar:
        free[:, 2] = 0.0  # a planar arm's task is in its plane
    dims = (2 if planar else 3) - N.shape[1]
    along_dir, moving = _directions(traj, _normals(surface, curved, x))
    if not moving:  # a hold: along the first axis of the plane's view at the start
        _, e1, _ = _plane_axes(_normals(surface, None, xd[:1])[0], planar)
        along_dir = np.tile(e1, (len(x), 1))
    along_dir = _free_part(along_dir, N, planar)
    along = np.sum(free * along_dir, axis=1)
    across = np.zeros(len(x))
    if dims >= 1 and N.shape[1] == 1 and not planar:
        across = np.sum(free * np.cross(along_dir, N[:, 0]), axis=1)
    tilt = _tool_tilt(traj, _normals(surface, curved, x), robot) if orientation else None
    d = depth[:, 0] if N.shape[1] == 1 else None
    return PathErrors(along, across, normal, d, tilt, moving, max(dims, 0))


def _free_part(directions: np.ndarray, N: np.ndarray, planar: bool) -> np.ndarray:
    """Unit directions made free of force (zero where none is free)."""
    G_inv = np.linalg.inv(np.einsum("kpi,kqi->kpq", N, N))
    coef = np.einsum("kpq,kqi,ki->kp", G_inv, N, directions)
    out = directions - np.einsum("kpi,kp->ki", N, coef)
    if planar:
        out[:, 2] = 0.0
    size = np.linalg.norm(out, axis=1)
    return np.where(size[:, None] > 1e-9, out / np.maximum(size, 1e-300)[:, None], 0.0)
