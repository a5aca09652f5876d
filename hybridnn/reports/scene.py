"""The meshcat scene of a run: the arm, the workpiece, the path, the trace, the force arrow.

The arm's geometry comes from Pinocchio (its URDF geometry loading and its meshcat
visualiser's loaders); this module adds what Pinocchio's visualiser lacks: the
translucent workpiece at the extent its links were checked against (a table's box of its
size and thickness, a sphere, a pipe of its length, a height map's grid; see
[`hybridnn.model.workpiece`][hybridnn.model.workpiece]), the desired path, the tool's trace,
the force arrow, a camera that frames the whole run, and the frames of an animation.
"""

from __future__ import annotations

import logging
import math
import warnings
from typing import Any

import meshcat
import meshcat.geometry as mg
import meshcat.transformations as mtf
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation
from pinocchio.visualize import MeshcatVisualizer

from hybridnn.exceptions import HybridNNError
from hybridnn.model.heightmap import HeightMap
from hybridnn.model.robot import RobotModel
from hybridnn.model.rotations import tool_axis_rotation
from hybridnn.model.surface_io import curved_from_dict
from hybridnn.model.workpiece import run_workpiece
from hybridnn.reports.curved_scene import curved_geometry, curved_material, solid_geometry
from hybridnn.simulation.trajectory import Trajectory

log = logging.getLogger(__name__)

ROOT = "hybridnn"
ROBOT = f"{ROOT}/robot"
FORCE_SCALE = 0.01  # [m/N]: a 20 N force is drawn 0.2 m long
SURFACE_COLOR = 0x3A7BD5
PATH_COLOR = 0x2CA02C
TRACE_COLOR = 0xD62728
ARROW_COLOR = 0xE6A100


def visual_model(robot: RobotModel) -> pin.GeometryModel:
    """The robot's visual geometry (reduced like the model when joints are locked)."""
    src = robot.source
    if src is None:
        raise HybridNNError("the robot has no URDF source to draw")
    dirs = list(src.package_dirs)
    full = robot.full_model
    if src.kind == "xml":
        geom = pin.buildGeomFromUrdfString(
            full, src.value, pin.GeometryType.VISUAL, package_dirs=dirs
        )
    else:
        path = src.value
        if src.kind == "example-robot-data":
            from example_robot_data.robots_loader import ROBOTS

            path = ROBOTS[src.value]().df_path
        geom = pin.buildGeomFromUrdf(full, path, pin.GeometryType.VISUAL, package_dirs=dirs)
    if robot.locked_joints:
        ids = [full.getJointId(n) for n in robot.locked_joints]
        _, geoms = pin.buildReducedModel(full, [geom], ids, robot.locked_configuration)
        geom = geoms[0]
    return geom


def _line(points: np.ndarray, color: int, width: float = 2.0) -> mg.Line:
    pts = np.asarray(points, dtype=np.float32).T
    return mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=color, linewidth=width))


def _floor_grid(half: float = 1.0, step: float = 0.1) -> mg.LineSegments:
    """A square grid of lines in the plane z = 0 (the arm's base)."""
    ticks = np.arange(-half, half + 1e-9, step)
    segs = []
    for c in ticks:
        segs += [[c, -half, 0.0], [c, half, 0.0], [-half, c, 0.0], [half, c, 0.0]]
    pts = np.asarray(segs, dtype=np.float32).T
    return mg.LineSegments(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=0x8A9099))


def _frame_to(axis_y: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """A transform at ``origin`` whose y axis is ``axis_y`` (meshcat cylinders lie along y)."""
    R = tool_axis_rotation(axis_y)  # z along axis
    T = np.eye(4)
    T[:3, :3] = np.column_stack([R[:, 0], R[:, 2], -R[:, 1]])  # y <- axis
    T[:3, 3] = origin
    return T


class RunScene:
    """The meshcat scene of one run: static parts once, a state per frame.

    Args:
        robot: The arm (its URDF source gives the visuals).
        surface: The surface as in ``Trajectory.meta["surface"]``.
        path: Desired tool path, ``(N, 2 or 3)`` [m].
        trace: Tool positions ``(N, 3)`` [m] (may be empty for a live run).
        configurations: Joint configurations the camera frames (the robot's reference
            configuration if omitted).
        workpiece: The workpiece as in ``Trajectory.meta["workpiece"]`` (what a scenario
            checked); if omitted, the one the surface has with the default keys.
    """

    def __init__(
        self,
        robot: RobotModel,
        surface: dict[str, Any],
        path: np.ndarray,
        trace: np.ndarray,
        configurations: np.ndarray | None = None,
        workpiece: dict[str, Any] | None = None,
    ) -> None:
        self.robot = robot
        self.configurations = (
            np.atleast_2d(robot.reference_configuration)
            if configurations is None or not len(configurations)
            else np.asarray(configurations, dtype=float)
        )
        self.visual = visual_model(self.robot)
        self.visual_data = self.visual.createData()
        self.data = self.robot.model.createData()
        #: A sphere, cylinder or height map, drawn as it is (None: planes, one slab each).
        self.curved = curved_from_dict(surface)
        planes = surface["planes"] if surface.get("type") == "planes" else [surface]
        #: Each plane's point and normal (a curved surface's tangent at its anchor): one
        #: slab and one force arrow per plane.
        self.planes = [
            (
                np.asarray(pl.get("point", pl.get("anchor")), dtype=float),
                np.asarray(pl["normal"], dtype=float),
            )
            for pl in planes
        ]
        self.point, self.normal = self.planes[0]  # the camera's reference plane
        self.planar = self.robot.task == "planar"
        self.path = (
            np.c_[path, np.zeros((len(path), 3 - path.shape[1]))] if path.shape[1] < 3 else path
        )
        self.trace = np.asarray(trace, dtype=float).reshape(-1, 3)
        #: The solids drawn: the extent the links are checked against.
        self.workpiece = run_workpiece(surface, workpiece, self.path)
        # Pinocchio's meshcat visualiser loads the geometry (meshes, primitives, colours);
        # its objects carry their own intrinsic transforms (cylinders turned from z to y).
        self.pinocchio = MeshcatVisualizer(self.robot.model, None, self.visual)
        self.nodes = [f"{ROBOT}/visuals/{g.name}" for g in self.visual.geometryObjects]

    @classmethod
    def from_trajectory(cls, traj: Trajectory) -> RunScene:
        """The scene of a saved run.

        Raises:
            HybridNNError: if the trajectory lacks the robot or surface description.
        """
        meta = traj.meta
        if not meta.get("robot") or not meta.get("surface"):
            raise HybridNNError("the trajectory has no robot or surface description to draw")
        # The camera frames the arm over the whole run (about 50 of its configurations).
        step = max(1, len(traj) // 50)
        configurations = np.r_[traj.q[::step], traj.q[-1:]] if len(traj) else None
        return cls(
            RobotModel.from_spec(meta["robot"]),
            meta["surface"],
            traj.x_desired,
            traj.position,
            configurations,
            meta.get("workpiece"),
        )

    # The planar arms live in the x-y plane with gravity along -y: turn that plane
    # upright (y -> z) so that "down" is down on screen.
    # The scene is also shifted so that what the camera should frame is at the origin:
    # meshcat 0.3.2's orbit controls always aim at the origin.
    def _rotation(self) -> np.ndarray:
        return mtf.rotation_matrix(math.pi / 2, [1, 0, 0]) if self.planar else np.eye(4)

    def root_transform(self) -> np.ndarray:
        """The transform of the scene's root: upright planar arms, framed box at the origin."""
        return mtf.translation_matrix(-self._target()) @ self._rotation()

    def _world(self, p: np.ndarray) -> np.ndarray:
        return (self._rotation()[:3, :3] @ p.T).T

    def _target(self) -> np.ndarray:
        if not hasattr(self, "_target_cache"):
            world = self._world(self.framed_points())
            self._target_cache = 0.5 * (world.min(axis=0) + world.max(axis=0))
        return self._target_cache

    def framed_points(self) -> np.ndarray:
        """What the camera frames: the trace, the path, the arm's joints, the surface."""
        return np.r_[
            self.trace, self.path, self._joint_points(), [self._surface_center(self.trace)]
        ]

    def draw_static(self, vis: meshcat.Visualizer) -> None:
        """Robot meshes, the surface slab, the desired path, the full trace and the camera."""
        vis[ROOT].set_transform(self.root_transform())
        self.pinocchio.initViewer(viewer=vis)
        with warnings.catch_warnings():  # a visual Pinocchio cannot draw is left out
            warnings.simplefilter("ignore", UserWarning)
            self.pinocchio.loadViewerModel(rootNodeName=ROBOT)
        pos, path = self.trace, self.path
        self.draw_workpiece(vis)
        if len(path) > 1:
            vis[f"{ROOT}/path"].set_object(_line(path, PATH_COLOR, 3.0))
        self.draw_trace(vis, pos)
        shaft = mg.Cylinder(1.0, radius=0.006)
        head = mg.Cylinder(0.04, radiusTop=0.0, radiusBottom=0.016)
        material = mg.MeshLambertMaterial(color=ARROW_COLOR)
        for i in range(len(self.planes)):
            vis[f"{self._arrow_node(i)}/shaft"].set_object(shaft, material)
            vis[f"{self._arrow_node(i)}/head"].set_object(head, material)
        self.set_camera(vis)

    def workpiece_pieces(self) -> list[tuple[str, Any, np.ndarray, bool]]:
        """``(node, geometry, transform, coloured by height)`` of each piece drawn.

        The workpiece's solids (``surface``, ``surface_1``, ...); a surface without a
        solid, the surface itself, sized to frame the path and the trace.
        """
        pieces = [piece for s in self.workpiece.solids for piece in solid_geometry(s)]
        if not pieces and self.curved is not None:
            pts = np.r_[self.trace, self.path]
            span = float(np.ptp(pts, axis=0).max()) if len(pts) else 0.2
            geometry, T = curved_geometry(self.curved, pts, max(0.4, 1.6 * span + 0.2))
            pieces = [(geometry, T, isinstance(self.curved, HeightMap))]
        return [
            (f"{ROOT}/surface" if i == 0 else f"{ROOT}/surface_{i}", g, T, by_height)
            for i, (g, T, by_height) in enumerate(pieces)
        ]

    def draw_workpiece(self, vis: meshcat.Visualizer) -> None:
        """The workpiece, translucent (a height map coloured by height)."""
        for node, geometry, T, by_height in self.workpiece_pieces():
            vis[node].set_object(geometry, curved_material(None, SURFACE_COLOR, by_height))
            vis[node].set_transform(T)

    def draw_trace(self, vis: meshcat.Visualizer, positions: np.ndarray) -> None:
        """The tool's trace as a line."""
        if len(positions) > 1:
            vis[f"{ROOT}/trace"].set_object(_line(positions, TRACE_COLOR, 2.0))

    def _surface_center(
        self, pos: np.ndarray, point: np.ndarray | None = None, normal: np.ndarray | None = None
    ) -> np.ndarray:
        point = self.point if point is None else point
        normal = self.normal if normal is None else normal
        pts = np.r_[pos, self.path]
        c = pts.mean(axis=0) if len(pts) else point
        return c - float(normal @ (c - point)) * normal

    @staticmethod
    def _arrow_node(i: int) -> str:
        """The force arrow of plane ``i`` (``force`` for the first: one plane, one arrow)."""
        return f"{ROOT}/force" if i == 0 else f"{ROOT}/force_{i}"

    def _joint_points(self) -> np.ndarray:
        """Joint origins in the framed configurations (so the whole arm is in view)."""
        pts: list[np.ndarray] = []
        for q in self.configurations:
            pin.forwardKinematics(self.robot.model, self.data, q)
            pts.extend(np.array(M.translation) for M in self.data.oMi)
        return np.array(pts)

    def set_camera(self, vis: meshcat.Visualizer) -> None:
        """A camera that frames the whole arm, the tool's motion and the surface."""
        world = self._world(self.framed_points())
        lo, hi = world.min(axis=0), world.max(axis=0)
        radius = 0.5 * float(np.linalg.norm(hi - lo)) + 0.1
        if self.planar:
            direction = np.array([0.1, -1.0, 0.15])  # in front of the upright plane
        else:
            direction = np.array([1.0, -1.3, 0.8])  # three-quarter view from the front
            n = self.normal
            n_h = np.array([n[0], n[1], 0.0])
            if np.linalg.norm(n_h) > 0.3 and direction @ n_h > 0:
                n_h /= np.linalg.norm(n_h)
                direction -= 2 * (direction @ n_h) * n_h  # stay on the arm's side of a wall
        direction = direction / np.linalg.norm(direction)
        offset = (2.6 if self.planar else 2.1) * radius * direction
        vis["/Axes"].set_property("visible", False)
        # A light, plain background: the blue surface and the arm stand out on it.
        vis["/Background"].set_property("top_color", [0.86, 0.88, 0.91])
        vis["/Background"].set_property("bottom_color", [0.55, 0.58, 0.63])
        # meshcat's own grid stays at the world origin; the scene is shifted, so draw a
        # floor of our own under the arm's base instead (3-D arms only).
        vis["/Grid"].set_property("visible", False)
        if not self.planar:
            vis[f"{ROOT}/floor"].set_object(_floor_grid())
        # The camera sits in a y-up frame under /Cameras/default: world (x, y, z) is (x, z, -y).
        vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
        )

    # ------------------------------------------------------------------ state
    def placements(self, q: np.ndarray) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """(node, transform without scale, mesh scale) of every visual at ``q``."""
        pin.forwardKinematics(self.robot.model, self.data, q)
        pin.updateGeometryPlacements(self.robot.model, self.data, self.visual, self.visual_data)
        out = []
        for i, (g, node) in enumerate(zip(self.visual.geometryObjects, self.nodes, strict=True)):
            T = self.visual_data.oMg[i].homogeneous
            out.append((node, T, np.asarray(g.meshScale)))
        return out

    def arrow(self, position: np.ndarray, force: float, plane: int = 0) -> tuple[np.ndarray, float]:
        """Transform and length of a plane's arrow: the force the tool applies, into it.

        It starts at the tool point and points along that plane's normal, so it shows
        through the translucent surface instead of hiding inside the tool.
        """
        normal = (
            self.planes[plane][1] if self.curved is None else self.curved.local(position).normal
        )
        return _frame_to(normal, position), max(FORCE_SCALE * abs(force), 1e-4)

    def show(self, vis: Any, q: np.ndarray, position: np.ndarray, force: Any) -> None:
        """Set the state on a live visualizer (``force``: one per plane, or a number)."""
        for node, T, scale in self.placements(q):
            vis[node].set_transform(T @ np.diag([*scale, 1.0]))
        for i, F in enumerate(np.atleast_1d(np.asarray(force, dtype=float))):
            T, length = self.arrow(position, float(F), i)
            node = self._arrow_node(i)
            vis[node].set_transform(T)
            vis[f"{node}/shaft"].set_transform(
                mtf.translation_matrix([0, length / 2, 0]) @ np.diag([1.0, length, 1.0, 1.0])
            )
            head = 1.0 if F > 0 else 1e-4
            vis[f"{node}/head"].set_transform(
                mtf.translation_matrix([0, length + 0.02, 0]) @ np.diag([head, head, head, 1.0])
            )

    def animate(
        self, vis: meshcat.Visualizer, traj: Trajectory, fps: int = 30, speed: float = 1.0
    ) -> Animation:
        """A meshcat animation of a run: one frame every ``1/fps`` s of replay time."""
        anim = Animation(default_framerate=fps)
        t_end = float(traj.t[-1]) if len(traj) else 0.0
        frames = int(t_end / speed * fps) + 1
        for k in range(frames):
            i = min(int(np.searchsorted(traj.t, k * speed / fps)), len(traj) - 1)
            with anim.at_frame(vis, k) as frame:
                for node, T, scale in self.placements(traj.q[i]):
                    frame[node].set_transform(T)
                    if np.any(scale != 1.0):
                        frame[node].set_property("scale", "vector3", scale.tolist())
                for j, F in enumerate(traj.force[i]):
                    T, length = self.arrow(traj.position[i], float(F), j)
                    node = self._arrow_node(j)
                    frame[node].set_transform(T)
                    frame[f"{node}/shaft"].set_property("position", "vector3", [0, length / 2, 0])
                    frame[f"{node}/shaft"].set_property("scale", "vector3", [1.0, length, 1.0])
                    head = 1.0 if F > 0 else 1e-4
                    frame[f"{node}/head"].set_property("position", "vector3", [0, length + 0.02, 0])
                    frame[f"{node}/head"].set_property("scale", "vector3", [head, head, head])
        return anim
