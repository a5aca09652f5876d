"""The arm's links against the workpiece: their clearance, before a run and during it.

The arm's collision model is its URDF's collision geometry (Pinocchio's
``GeometryModel``, ``pin.COLLISION``, reduced as the model is when joints are locked),
each mesh replaced by its convex hull (coal's): the hull contains the mesh, so a clearance
is never overstated, and coal's GJK/EPA on a hull is about 25 times faster than on the
mesh (the panda's 16 moving links against a box: 12 us against 313 us). The workpiece is
the solid behind the surface ([`hybridnn.model.workpiece`][hybridnn.model.workpiece]).
A link's clearance is coal's signed distance to a solid (negative: how deep it is inside);
coal has no distance to a height field, so a link is measured to the field's bounding box
and, where it comes within the clearance of that box, tested for contact with the field
itself (its depth read from the contact; a height map's clearance is then a lower bound).

The tool is what touches: everything beyond the wrist, the links carried by the tool
frame's parent joint (its body and the bodies of the joints below it: fingers, locked or
moving), where they reach into the contact region, keep no clearance; they are held to the
contact's depth instead ([`ToolContact`][]: no deeper than the tool point, but at its tip),
so a tool that would touch beside the modelled contact (open fingertips, a flange in a
corner) is refused or stopped as a link inside is. The contact region is what lies no more than
``TOOL_RADIUS`` behind the tool point along the direction the tool points (from the joint
behind it, [`joint_behind_tool`][hybridnn.model.tool_axis.joint_behind_tool], to the tool
point, at the reference posture), or beyond: the tool's tip (the panda's fingers; the
kinova's, 2.4 mm past its end-effector frame and 6 cm to its sides; a flange's own link;
the z1's gripper), not the hand behind it (the panda's, 3.7 cm behind its tool point; the
kinova's, 4 cm behind). Without a joint behind the tool, the region is the sphere of
``TOOL_RADIUS`` around the tool point. Every other link keeps ``clearance`` [m] (default
0: none inside) from every solid:

- before the run, [`LinkClearance.check_path`][] at the configurations the task check's
  inverse kinematics finds along the desired path
  ([`check_task`][hybridnn.control.feasibility.check_task], from the start): the first
  sample where a link is inside refuses the task, naming the link, the time and the
  clearance (the arm's base, which never moves, is checked there only);
- during it, [`workpiece_breach`][] every ``CHECK_INTERVAL`` of simulated time (the
  interface of [`step_breach`][hybridnn.simulation.limits.step_breach]: empty, or why the
  run stops), so a run whose elbow goes into the table fails, named, when it happens.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from hybridnn._checks import positive
from hybridnn.exceptions import ConfigurationError, RobotLoadError
from hybridnn.model.robot import RobotModel
from hybridnn.model.tool_axis import axis_of, joint_behind_tool, nearest_axis
from hybridnn.model.urdf import erd_robots
from hybridnn.model.workpiece import Solid, Workpiece

log = logging.getLogger(__name__)

#: The tool's contact region [m]: a link beyond the wrist that reaches to within this of
#: the tool point's level (along the direction the tool points), or beyond it, is the
#: tool, which touches.
TOOL_RADIUS = 0.02
#: How much deeper than the tool point a tool link may be beside the tool's tip [m].
TOOL_SLACK = 1e-3
#: A run checks its links every this much simulated time [s] (``round(CHECK_INTERVAL /
#: period)`` control periods, at least one).
CHECK_INTERVAL = 0.01


class WorkpieceCollisionError(ConfigurationError):
    """A link inside the workpiece on the desired path: the message names link and time."""


@dataclass(frozen=True)
class Clearance:
    """The link nearest the workpiece.

    Attributes:
        distance: Its clearance [m] (negative: that deep inside); against a height field
            not touched, a lower bound.
        link: The link's name.
        solid: The solid's name.
    """

    distance: float
    link: str
    solid: str


def _link_name(geometry_name: str) -> str:
    """A URDF geometry's link: Pinocchio names it ``<link>_<index>``."""
    head, _, tail = geometry_name.rpartition("_")
    return head if head and tail.isdigit() else geometry_name


def _erd_urdf(name: str) -> str:
    """An example-robot-data arm's URDF file, found as its loader finds it (not building it)."""
    from example_robot_data.robots_loader import getModelPath

    loader = erd_robots()[name]
    if not loader.urdf_filename:  # an SDF arm: its loader knows
        return str(loader().df_path)
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    return os.path.join(getModelPath(sub), sub)


def collision_model(robot: RobotModel) -> pin.GeometryModel:
    """The arm's URDF collision geometry, reduced like its model, meshes as convex hulls.

    Raises:
        RobotLoadError: for an arm without a URDF source, or collision meshes not found.
    """
    src = robot.source
    if src is None:
        raise RobotLoadError("the arm has no URDF source: give its collision geometry")
    dirs = list(src.package_dirs)
    full = robot.full_model
    try:
        if src.kind == "xml":
            geom = pin.buildGeomFromUrdfString(full, src.value, pin.COLLISION, package_dirs=dirs)
        else:
            path = _erd_urdf(src.value) if src.kind == "example-robot-data" else src.value
            geom = pin.buildGeomFromUrdf(full, path, pin.COLLISION, package_dirs=dirs)
    except (ValueError, RuntimeError) as exc:
        raise RobotLoadError(f"the arm's collision geometry does not load: {exc}") from exc
    if robot.locked_joints:
        ids = [full.getJointId(n) for n in robot.locked_joints]
        geom = pin.buildReducedModel(full, [geom], ids, robot.locked_configuration)[1][0]
    for go in geom.geometryObjects:
        if isinstance(go.geometry, coal.BVHModelBase) and go.geometry.num_vertices >= 4:
            go.geometry = _hull(go.geometry)
    return geom


def _hull(mesh: coal.BVHModelBase) -> coal.CollisionGeometry:
    """A mesh's convex hull, its vertices only (a flat mesh, which has none, is kept).

    Not the mesh's ``buildConvexRepresentation``: that keeps every vertex of the mesh in
    its hull, and coal's support search on it can stop at one inside (the kinova's hand,
    22165 vertices, measured 5.40 cm from a table its lowest vertex is 3.96 cm above).
    """
    points = coal.StdVec_Vec3s()
    points.extend(list(np.asarray(mesh.vertices(), dtype=float)))
    try:
        return coal.Convex.convexHull(points, False, None)
    except (RuntimeError, ValueError):
        return mesh


def _contact_region(tool: np.ndarray, behind: np.ndarray | None, radius: float) -> Any:
    """The contact region in the world: a half-space, or a sphere, and its placement.

    The half-space of the points no more than ``radius`` behind the ``tool`` point along
    the direction from the joint behind the tool to it (``behind``: that joint's offset
    from the tool [m]); without one (None), the sphere of ``radius`` around the tool point.
    """
    if behind is None:
        return coal.Sphere(radius), pin.SE3(np.eye(3), tool)
    a = -behind / np.linalg.norm(behind)  # where the tool points
    # coal's half-space is n . x <= d: here a . x >= a . tool - radius
    return coal.Halfspace(-a, float(-a @ tool + radius)), pin.SE3.Identity()


def tool_links(robot: RobotModel, geometry: pin.GeometryModel, radius: float) -> list[str]:
    """The links that are the tool (see the module docstring), at the reference posture.

    The links carried by the tool frame's parent joint (its body and the bodies of the
    joints below it) that reach into the contact region.

    Args:
        robot: The arm.
        geometry: Its collision model ([`collision_model`][]).
        radius: The contact region's depth behind the tool point [m].
    """
    model = robot.model
    q = robot.reference_configuration
    joint, behind, _ = joint_behind_tool(robot, q)
    carried = set(model.subtrees[model.frames[robot.frame_id].parentJoint])
    data, gdata = model.createData(), geometry.createData()
    pin.updateGeometryPlacements(model, data, geometry, gdata, q)
    tool = robot.kinematics(q)[0]
    region, where = _contact_region(tool, behind if joint > 0 else None, radius)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    return sorted(
        {
            _link_name(go.name)
            for go, placed in zip(geometry.geometryObjects, gdata.oMg, strict=True)
            if go.parentJoint in carried
            and coal.distance(go.geometry, placed, region, where, req, res) <= 0.0
        }
    )


def _bounds(solid: Solid) -> Solid:
    """A height field's bounding box: its grid's footprint, from its bottom to its top."""
    assert solid.heights is not None
    ext_x, ext_y, bottom = solid.dims
    top = float(solid.heights.max())
    T = solid.transform.copy()
    T[2, 3] = 0.5 * (bottom + top)
    return Solid(solid.name, "box", (ext_x, ext_y, top - bottom), T)


def _geometry_model(
    geometry: Sequence[pin.GeometryObject], solids: Sequence[Solid]
) -> tuple[pin.GeometryModel, pin.GeometryData]:
    """The links and the solids (on the world) in one model, every link paired with every solid."""
    model = pin.GeometryModel()
    for go in geometry:
        model.addGeometryObject(go)
    for s in solids:
        M = pin.SE3(s.transform[:3, :3], s.transform[:3, 3])
        model.addGeometryObject(pin.GeometryObject(s.name, 0, M, s.shape()))
    for i in range(len(geometry)):
        for j in range(len(solids)):
            model.addCollisionPair(pin.CollisionPair(i, len(geometry) + j))
    return model, model.createData()


class _Pairs:
    """Links against solids: coal's distances; a height field's contact where it may touch.

    A height field has no distance in coal: its bounding box takes its place in the
    distances, and a link closer than the margin to that box is tested for contact with
    the height field itself (its depth read from the contact).
    """

    def __init__(
        self, geometry: Sequence[pin.GeometryObject], solids: Sequence[Solid], margin: float
    ) -> None:
        heights = [s for s in solids if s.kind == "heightfield"]
        boxes = [_bounds(s) if s.kind == "heightfield" else s for s in solids]
        self.model, self.data = _geometry_model(geometry, boxes)
        self.names = [(_link_name(go.name), s.name) for go in geometry for s in boxes]
        self.margin = margin
        #: The height fields' own model, and its pair behind each distance pair of a box.
        self.fine, self.fine_data = _geometry_model(geometry, heights)
        self.refine: dict[int, int] = {}
        for i in range(len(geometry)):
            for j, s in enumerate(solids):
                if s.kind == "heightfield":
                    self.refine[i * len(solids) + j] = i * len(heights) + heights.index(s)
        for req in self.fine_data.collisionRequests:
            req.enable_contact, req.security_margin = True, margin

    def _refined(self, model: pin.Model, data: pin.Data, k: int, box: float) -> float:
        """Pair ``k``'s clearance to its height field (a lower bound if not in contact)."""
        if box >= self.margin:
            return box
        f = self.refine[k]
        pin.updateGeometryPlacements(model, data, self.fine, self.fine_data)
        res = self.fine_data.collisionResults[f]
        res.clear()
        pin.computeCollision(self.fine, self.fine_data, f)
        if res.isCollision():
            return -abs(float(res.getContact(0).penetration_depth))
        return self.margin

    def nearest(
        self, model: pin.Model, data: pin.Data, q: np.ndarray, quick: bool = False
    ) -> Clearance | None:
        """The pair nearest (the deepest inside), or None without pairs.

        ``quick``: None where every link keeps the margin (a run's test, one distance read).
        """
        if not self.names:
            return None
        k = pin.computeDistances(model, data, self.model, self.data, q)
        least = float(self.data.distanceResults[k].min_distance)
        if (quick and least >= self.margin) or not self.refine:
            return None if quick and least >= self.margin else Clearance(least, *self.names[k])
        d = np.array([r.min_distance for r in self.data.distanceResults])
        for p in self.refine:
            d[p] = self._refined(model, data, p, float(d[p]))
        k = int(np.argmin(d))
        return Clearance(float(d[k]), *self.names[k])


def _points(geometry: coal.CollisionGeometry) -> np.ndarray:
    """A link geometry's points ``(k, 3)`` in its own frame.

    A hull's vertices, a box's corners, else its bounding box's corners (which contain it).
    """
    if isinstance(geometry, coal.ConvexBase):
        return np.asarray(geometry.points(), dtype=float).reshape(-1, 3)
    if isinstance(geometry, coal.Box):
        lo, hi = -np.asarray(geometry.halfSide), np.asarray(geometry.halfSide)
    else:
        geometry.computeLocalAABB()
        lo, hi = np.asarray(geometry.aabb_local.min_), np.asarray(geometry.aabb_local.max_)
    return np.array([[(lo, hi)[i >> k & 1][k] for k in range(3)] for i in range(8)])


@dataclass(frozen=True)
class ToolDepth:
    """A tool link deeper in the workpiece than the tool point, beside the tool's tip.

    Attributes:
        excess: How much deeper than the tool point [m].
        link: The link's name.
        solid: The solid's name.
        across: Its point's distance across the tool axis [m].
    """

    excess: float
    link: str
    solid: str
    across: float


class ToolContact:
    """The tool's own links against the workpiece: where they are deeper than the tool point.

    The contact is modelled at the tool point, so the tool's links, excused from the
    clearance ([`tool_links`][]), may be as deep in the workpiece as the tool point (plus
    ``slack``) anywhere, and deeper only within ``radius`` of it across the tool's axis (its
    tip: the panda's rubber pads reach 9.5 mm past ``panda_hand_tcp``, 1.8 cm across). A
    point of a tool link deeper than that elsewhere is where the arm would really touch,
    where no contact is modelled: a link through the workpiece (the kinova's open
    fingertips, 10 cm beside its frame and 2.4 mm past it, inside a table its frame
    presses; the ur5's flange disc, 45 deg into a corner, in the fence).

    Args:
        robot: The arm.
        workpiece: The solids.
        geometry: The arm's collision model ([`collision_model`][]).
        tool: The tool's links.
        radius: The tool's tip across its axis [m].
        slack: How much deeper than the tool point a tool link may be elsewhere [m].
    """

    def __init__(
        self,
        robot: RobotModel,
        workpiece: Workpiece,
        geometry: pin.GeometryModel,
        tool: Sequence[str],
        radius: float = TOOL_RADIUS,
        slack: float = TOOL_SLACK,
    ) -> None:
        """Keep the tool links' points and the solids."""
        self.robot, self.solids = robot, list(workpiece.solids)
        #: The direction the tool points, in the tool frame's axes: the frame's axis
        #: nearest the direction from the joint behind the tool to the tool point at the
        #: reference posture (as [`approach_axis`][hybridnn.model.tool_axis.approach_axis]).
        joint, behind, rotation = joint_behind_tool(robot, robot.reference_configuration)
        name = nearest_axis(rotation, -behind)[0]
        self.axis = None if joint == 0 else axis_of(np.eye(3), name)
        self.radius = positive(radius, "tool_radius")
        self.slack = positive(slack, "tool_slack", allow_zero=True)
        self.model, self.data = robot.model, robot.model.createData()
        objects = [go for go in geometry.geometryObjects if _link_name(go.name) in tool]
        self.links = [
            (go.parentJoint, go.placement, _link_name(go.name), _points(go.geometry))
            for go in objects
        ]
        #: Where each link's points end in their concatenation.
        self._ends = np.cumsum([len(p) for *_, p in self.links])
        #: coal's distances of the same links: where none is deeper than the tool point
        #: (plus slack), no point of theirs is (a height field's box: a lower bound).
        self._pairs = _Pairs(objects, self.solids, 0.0)

    def _depth(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The deepest solid of each point: its depth and its index."""
        depths = np.array([s.depth(points) for s in self.solids])
        which = np.argmax(depths, axis=0)
        return depths[which, np.arange(len(points))], which

    def deepest(self, q: np.ndarray) -> ToolDepth | None:
        """The tool link deepest beyond the tool point's depth plus ``slack``, beside its tip.

        None: no tool link is.
        """
        if not self.links or not self.solids:
            return None
        near = self._pairs.nearest(self.model, self.data, q)  # the joints placed at q
        tool, axis, world = self._placed(q, moved=True)
        own = max(float(self._depth(tool[None])[0][0]), 0.0)
        if near is None or -near.distance <= own + self.slack:
            return None
        rel = world - tool
        if axis is not None:
            rel = rel - np.outer(rel @ axis, axis)
        across = np.linalg.norm(rel, axis=1)  # without an axis, from the tool point
        beside = np.flatnonzero(across > self.radius)
        if not beside.size:
            return None
        depth, which = self._depth(world[beside])
        k = int(np.argmax(depth))
        if depth[k] - own <= self.slack:
            return None
        i = int(beside[k])
        link = self.links[int(np.searchsorted(self._ends, i, side="right"))][2]
        solid = self.solids[int(which[k])].name
        return ToolDepth(float(depth[k] - own), link, solid, float(across[i]))

    def reach(self, q: np.ndarray) -> float:
        """How far the tool's links reach past the tool point along its axis, beside its tip [m].

        0 without an axis or a point beside the tip past the tool point.
        """
        if self.axis is None or not self.links:
            return 0.0
        tool, axis, world = self._placed(q)
        assert axis is not None
        rel = world - tool
        along = rel @ axis
        beside = np.linalg.norm(rel - np.outer(along, axis), axis=1) > self.radius
        return max(float(along[beside].max()), 0.0) if beside.any() else 0.0

    def _placed(
        self, q: np.ndarray, moved: bool = False
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """The tool point, the direction it points and the tool links' points, at ``q``.

        ``moved``: the joints are already placed at ``q`` (coal's distances placed them).
        """
        if not moved:
            pin.forwardKinematics(self.model, self.data, q)
        oMf = pin.updateFramePlacement(self.model, self.data, self.robot.frame_id)
        axis = None if self.axis is None else oMf.rotation @ self.axis
        world = np.concatenate(
            [
                points @ placed.rotation.T + placed.translation
                for placed, points in (
                    (self.data.oMi[joint] * placement, points)
                    for joint, placement, _, points in self.links
                )
            ]
        )
        return oMf.translation.copy(), axis, world

    def message(self, d: ToolDepth) -> str:
        """What a refusal or a stopped run says of ``d``."""
        return (
            f"tool link {d.link!r} is {1e3 * d.excess:.3g} mm deeper in {d.solid} than the "
            f"tool point, {100 * d.across:.3g} cm across the tool axis (the tool's tip is "
            f"{100 * self.radius:g} cm across, {1e3 * self.slack:g} mm of slack beside it): "
            "the arm touches there, where no contact is modelled"
        )


def tip_offset(robot: RobotModel, *, radius: float = TOOL_RADIUS) -> np.ndarray | None:
    """The ``tool_offset`` that puts the tool point at the tool's tip, in its frame's axes [m].

    Where the tool's links reach past the tool frame beside its tip (more than
    [`TOOL_SLACK`][] along the direction it points, at the reference posture: the kinova's
    open fingertips 2.4 mm, the z1's jaw 5 cm), pressing with the frame would touch there
    first ([`ToolContact`][]); the offset moves the tool point that far along its axis.
    None: the frame is the tip (the panda's, the ur5's), or the arm has no geometry.

    Raises:
        RobotLoadError: for an arm whose collision geometry does not load.
    """
    geom = collision_model(robot)
    contact = ToolContact(robot, Workpiece(()), geom, tool_links(robot, geom, radius), radius)
    reach = contact.reach(robot.reference_configuration)
    if reach <= TOOL_SLACK or contact.axis is None:
        return None
    return np.asarray(reach * contact.axis)


@dataclass(frozen=True)
class PathClearance:
    """What [`LinkClearance.check_path`][] found (it raised if a link was inside).

    Attributes:
        t: The checked times [s].
        distance: The least clearance of a checked link at each ``(len(t),)`` [m].
        nearest: The least clearance over the path (its link and solid), None without
            checked links.
        at: Its time [s].
    """

    t: np.ndarray
    distance: np.ndarray
    nearest: Clearance | None
    at: float


class LinkClearance:
    """An arm's links checked against a workpiece (see the module docstring).

    Args:
        robot: The arm (its URDF gives the collision geometry).
        workpiece: The solids.
        clearance: What every link but the tool keeps from every solid [m].
        period: The control period [s]: a run checks every ``CHECK_INTERVAL / period``.
        geometry: The arm's collision model (default: [`collision_model`][]).
        tool_radius: The contact region's depth behind the tool point [m], and the tool's
            tip across its axis ([`ToolContact`][]).

    Raises:
        ConfigurationError: for a negative clearance or a tool radius or period that is
            not positive.
        RobotLoadError: for an arm whose collision geometry does not load.
    """

    def __init__(
        self,
        robot: RobotModel,
        workpiece: Workpiece,
        *,
        clearance: float = 0.0,
        period: float = 1e-3,
        geometry: pin.GeometryModel | None = None,
        tool_radius: float = TOOL_RADIUS,
    ) -> None:
        """Split the geometry into the tool, the base and the moving links; pair them."""
        self.robot, self.workpiece = robot, workpiece
        self.clearance = positive(clearance, "clearance", allow_zero=True)
        self.every = max(1, round(CHECK_INTERVAL / positive(period, "period")))
        radius = positive(tool_radius, "tool_radius")
        geom = collision_model(robot) if geometry is None else geometry
        #: The links not checked (they touch), and the checked ones.
        self.tool = tool_links(robot, geom, radius)
        base: list[pin.GeometryObject] = []
        moving: list[pin.GeometryObject] = []
        for go in geom.geometryObjects:
            if _link_name(go.name) not in self.tool:
                (base if go.parentJoint == 0 else moving).append(go)
        self.links = sorted({_link_name(g.name) for g in (*base, *moving)})
        self._moving = _Pairs(moving, workpiece.solids, self.clearance)
        self._base = _Pairs(base, workpiece.solids, self.clearance)
        self._model, self._data = robot.model, robot.model.createData()
        #: The tool's links held to the tool point's depth beside its tip.
        self.contact = ToolContact(robot, workpiece, geom, self.tool, radius)
        #: What the last [`check_path`][hybridnn.simulation.collisions.LinkClearance.check_path]
        #: found (None before one).
        self.path: PathClearance | None = None
        if not self.links and workpiece.solids:
            log.info("the arm has no collision geometry: its links are not checked")

    def nearest(self, q: np.ndarray, *, base: bool = True) -> Clearance | None:
        """The checked link nearest the workpiece at ``q`` (None: none is checked)."""
        found = [
            c
            for pairs in (self._moving, *((self._base,) if base else ()))
            if (c := pairs.nearest(self._model, self._data, q)) is not None
        ]
        return min(found, key=lambda c: c.distance) if found else None

    def _message(self, c: Clearance) -> str:
        where = (
            f"{100 * -c.distance:.3g} cm inside"
            if c.distance < 0
            else f"{100 * c.distance:.3g} cm from"
        )
        tool = ", ".join(map(repr, self.tool)) or "none"
        return (
            f"link {c.link!r} is {where} {c.solid} (clearance {100 * c.distance:.3g} cm; "
            f"every link but the tool ({tool}) keeps at least {100 * self.clearance:g} cm)"
        )

    def check_path(self, times: np.ndarray, configurations: np.ndarray) -> PathClearance:
        """Refuse the first configuration where a checked link is inside the workpiece.

        Args:
            times: The path's sample times ``(N,)`` [s].
            configurations: The arm's configuration at each ``(N, nq)`` (a task check's).

        Raises:
            WorkpieceCollisionError: naming the link, the time and the clearance.
        """
        distance = np.full(len(times), np.inf)
        nearest: Clearance | None = None
        at = 0.0
        for k, (t, q) in enumerate(zip(times, configurations, strict=True)):
            c = self.nearest(np.asarray(q, dtype=float), base=k == 0)
            if c is None:
                continue
            distance[k] = c.distance
            if nearest is None or c.distance < nearest.distance:
                nearest, at = c, float(t)
            if c.distance < self.clearance:
                raise WorkpieceCollisionError(
                    f"at t = {t:.3f} s of the desired path, {self._message(c)}; place the "
                    "workpiece where the arm works above it: move [surface] point or center, "
                    "shrink its size, move the path ([motion] start) or give the start "
                    "posture ([robot] ik_seed or q0)"
                )
            deep = self.contact.deepest(np.asarray(q, dtype=float))
            if deep is not None:
                raise WorkpieceCollisionError(
                    f"at t = {t:.3f} s of the desired path, {self.contact.message(deep)}; "
                    "put the tool frame where the arm touches ([robot] frame), turn the tool "
                    "([robot] tool_axis) or change the surface"
                )
        self.path = PathClearance(np.asarray(times, dtype=float), distance, nearest, at)
        return self.path

    def breach(self, q: np.ndarray, k: int) -> str:
        """Why period ``k``'s end state ``q`` stops a run (empty: it does not).

        Checked every [`every`][hybridnn.simulation.collisions.LinkClearance] periods
        (the ``every``-th, ``2 every``-th, ...): the moving links' clearance, then the
        tool's depth ([`ToolContact`][]).
        """
        if (k + 1) % self.every:
            return ""
        c = self._moving.nearest(self._model, self._data, q, quick=True)
        if c is not None and c.distance < self.clearance:
            return self._message(c)
        deep = self.contact.deepest(q)
        return "" if deep is None else self.contact.message(deep)

    def describe(self) -> dict[str, Any]:
        """JSON-able: the workpiece, the checked and excused links, the clearance, the rate.

        With the least clearance the path check found (``path_clearance``: distance [m],
        link, solid, time [s]; None before a check or without checked links).
        """
        found = None if self.path is None else self.path.nearest
        return {
            **self.workpiece.to_dict(),
            "links": self.links,
            "tool": self.tool,
            "clearance": self.clearance,
            "every": self.every,
            "path_clearance": None
            if found is None or self.path is None
            else {
                "distance": found.distance,
                "link": found.link,
                "solid": found.solid,
                "t": self.path.at,
            },
        }


def workpiece_breach(check: LinkClearance | None, q: np.ndarray, k: int) -> str:
    """[`LinkClearance.breach`][] where a run has a workpiece check (empty without one)."""
    return "" if check is None else check.breach(q, k)
