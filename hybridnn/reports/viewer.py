"""See a run in meshcat: the arm, the surface, the path, the tool's trace, the force arrow.

- :func:`export_html` writes one self-contained HTML page that replays a trajectory
  with no server and no network (meshcat's JavaScript, from the installed package, is
  inlined). The scene commands are inlined in a fixed order and run synchronously, so
  the page is deterministic; ``page.html#t=2.5`` opens paused at t = 2.5 s.
- :class:`LiveViewer` starts a meshcat server (shut down with the viewer, and with the
  parent process even if that one is killed), draws the scene and updates it, throttled
  to a frame rate of wall time, while a simulation runs or during a replay.

Everything a scene needs is in the trajectory's metadata (robot spec, surface, desired
path), so a run directory can be viewed later on its own.
"""

from __future__ import annotations

import base64
import ctypes
import logging
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import meshcat.transformations as mtf
import numpy as np
import pinocchio as pin
import umsgpack
from meshcat.animation import Animation

from hybridnn.exceptions import HybridNNError
from hybridnn.model.robot import RobotModel
from hybridnn.model.rotations import tool_axis_rotation
from hybridnn.simulation.trajectory import Trajectory, atomic_write_text

log = logging.getLogger(__name__)

ROOT = "hybridnn"
FORCE_SCALE = 0.01  # [m/N]: a 20 N force is drawn 0.2 m long
SURFACE_COLOR = 0x3A7BD5
PATH_COLOR = 0x2CA02C
TRACE_COLOR = 0xD62728
ARROW_COLOR = 0xE6A100


# ---------------------------------------------------------------------- windows
class _RecordingWindow:
    """A meshcat window that keeps every command, with meshcat's random object UUIDs
    replaced by sequential ones so that the same run always gives the same page."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []
        self._uuids: dict[str, str] = {}

    def send(self, command: Any) -> None:
        data = command.lower()
        self._collect(data)
        self.commands.append(umsgpack.packb(self._rename(data)))

    def _collect(self, obj: Any) -> None:
        if isinstance(obj, dict):
            for k, v in obj.items():
                if k == "uuid" and isinstance(v, str) and v not in self._uuids:
                    self._uuids[v] = f"00000000-0000-4000-8000-{len(self._uuids):012d}"
                self._collect(v)
        elif isinstance(obj, list):
            for v in obj:
                self._collect(v)

    def _rename(self, obj: Any) -> Any:
        if isinstance(obj, dict):
            return {k: self._rename(v) for k, v in obj.items()}
        if isinstance(obj, list):
            return [self._rename(v) for v in obj]
        if isinstance(obj, str):
            return self._uuids.get(obj, obj)
        return obj


# ---------------------------------------------------------------------- scene
def _visual_model(robot: RobotModel) -> pin.GeometryModel:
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
    """

    def __init__(
        self,
        robot: RobotModel,
        surface: dict[str, Any],
        path: np.ndarray,
        trace: np.ndarray,
        configurations: np.ndarray | None = None,
    ) -> None:
        self.robot = robot
        self.configurations = (
            np.atleast_2d(robot.reference_configuration)
            if configurations is None or not len(configurations)
            else np.asarray(configurations, dtype=float)
        )
        self.visual = _visual_model(self.robot)
        self.visual_data = self.visual.createData()
        self.data = self.robot.model.createData()
        self.point = np.asarray(surface["point"], dtype=float)
        self.normal = np.asarray(surface["normal"], dtype=float)
        self.planar = self.robot.task == "planar"
        self.path = (
            np.c_[path, np.zeros((len(path), 3 - path.shape[1]))] if path.shape[1] < 3 else path
        )
        self.trace = np.asarray(trace, dtype=float).reshape(-1, 3)
        self.nodes = [f"{ROOT}/robot/{g.name}" for g in self.visual.geometryObjects]
        # meshcat cylinders lie along y, Pinocchio's along z: turn them by +90 deg about x.
        turn = mtf.rotation_matrix(math.pi / 2, [1, 0, 0])
        self.corrections = [
            turn
            if type(g.geometry).__name__ == "Cylinder"
            and not g.meshPath.endswith((".dae", ".stl", ".obj"))
            else np.eye(4)
            for g in self.visual.geometryObjects
        ]

    @classmethod
    def from_trajectory(cls, traj: Trajectory) -> RunScene:
        """The scene of a saved run.

        Raises:
            HybridNNError: if the trajectory lacks the robot or surface description.
        """
        meta = traj.meta
        if not meta.get("robot") or not meta.get("surface"):
            raise HybridNNError("the trajectory has no robot or surface description to draw")
        scene = cls(
            RobotModel.from_spec(meta["robot"]), meta["surface"], traj.x_desired, traj.position
        )
        scene.traj = traj
        return scene

    # The planar arms live in the x-y plane with gravity along -y: turn that plane
    # upright (y -> z) so that "down" is down on screen.
    # The scene is also shifted so that what the camera should frame is at the origin:
    # meshcat 0.3.2's orbit controls always aim at the origin.
    def _rotation(self) -> np.ndarray:
        return mtf.rotation_matrix(math.pi / 2, [1, 0, 0]) if self.planar else np.eye(4)

    def root_transform(self) -> np.ndarray:
        return mtf.translation_matrix(-self._target()) @ self._rotation()

    def _world(self, p: np.ndarray) -> np.ndarray:
        return (self._rotation()[:3, :3] @ p.T).T

    def _target(self) -> np.ndarray:
        if not hasattr(self, "_target_cache"):
            world = self._world(self._framed_points())
            self._target_cache = 0.5 * (world.min(axis=0) + world.max(axis=0))
        return self._target_cache

    def _framed_points(self) -> np.ndarray:
        return np.r_[
            self.trace, self.path, self._joint_points(), [self._surface_center(self.trace)]
        ]

    def draw_static(self, vis: meshcat.Visualizer) -> None:
        """Robot meshes, the surface slab, the desired path, the full trace and the camera."""
        vis[ROOT].set_transform(self.root_transform())
        for g, node in zip(self.visual.geometryObjects, self.nodes, strict=True):
            obj = _geometry_object(g)
            if obj is not None:
                vis[node].set_object(*obj)
        pos, path = self.trace, self.path
        pts = np.r_[pos, path]
        span = float(np.ptp(pts, axis=0).max()) if len(pts) else 0.2
        size = max(0.4, 1.6 * span + 0.2)
        thickness = 0.01
        slab = mg.Box([size, size, thickness])
        vis[f"{ROOT}/surface"].set_object(
            slab, mg.MeshLambertMaterial(color=SURFACE_COLOR, opacity=0.45, transparent=True)
        )
        R = tool_axis_rotation(self.normal)
        center = self._surface_center(pos)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = center + 0.5 * thickness * self.normal  # the slab lies behind the surface
        vis[f"{ROOT}/surface"].set_transform(T)
        if len(path) > 1:
            vis[f"{ROOT}/path"].set_object(_line(path, PATH_COLOR, 3.0))
        self.draw_trace(vis, pos)
        shaft = mg.Cylinder(1.0, radius=0.006)
        head = mg.Cylinder(0.04, radiusTop=0.0, radiusBottom=0.016)
        material = mg.MeshLambertMaterial(color=ARROW_COLOR)
        vis[f"{ROOT}/force/shaft"].set_object(shaft, material)
        vis[f"{ROOT}/force/head"].set_object(head, material)
        self.set_camera(vis)

    def draw_trace(self, vis: meshcat.Visualizer, positions: np.ndarray) -> None:
        """The tool's trace as a line."""
        if len(positions) > 1:
            vis[f"{ROOT}/trace"].set_object(_line(positions, TRACE_COLOR, 2.0))

    def _surface_center(self, pos: np.ndarray) -> np.ndarray:
        pts = np.r_[pos, self.path]
        c = pts.mean(axis=0) if len(pts) else self.point
        return c - float(self.normal @ (c - self.point)) * self.normal

    def _joint_points(self) -> np.ndarray:
        """Joint origins in the framed configurations (so the whole arm is in view)."""
        pts = []
        for q in self.configurations:
            pin.forwardKinematics(self.robot.model, self.data, q)
            pts.extend(np.array(M.translation) for M in self.data.oMi)
        return np.array(pts)

    def set_camera(self, vis: meshcat.Visualizer) -> None:
        """A camera that frames the whole arm, the tool's motion and the surface."""
        world = self._world(self._framed_points())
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
            T = self.visual_data.oMg[i].homogeneous @ self.corrections[i]
            out.append((node, T, np.asarray(g.meshScale)))
        return out

    def arrow(self, position: np.ndarray, force: float) -> tuple[np.ndarray, float]:
        """Transform and length of the arrow: the force the tool applies, into the surface.

        It starts at the tool point and points along the normal, so it shows through the
        translucent surface instead of hiding inside the tool.
        """
        return _frame_to(self.normal, position), max(FORCE_SCALE * abs(force), 1e-4)

    def show(self, vis: Any, q: np.ndarray, position: np.ndarray, force: float) -> None:
        """Set the state on a live visualizer."""
        for node, T, scale in self.placements(q):
            vis[node].set_transform(T @ np.diag([*scale, 1.0]))
        T, length = self.arrow(position, force)
        vis[f"{ROOT}/force"].set_transform(T)
        vis[f"{ROOT}/force/shaft"].set_transform(
            mtf.translation_matrix([0, length / 2, 0]) @ np.diag([1.0, length, 1.0, 1.0])
        )
        head = 1.0 if force > 0 else 1e-4
        vis[f"{ROOT}/force/head"].set_transform(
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
            i = int(min(np.searchsorted(traj.t, k * speed / fps), len(traj) - 1))
            with anim.at_frame(vis, k) as frame:
                for node, T, scale in self.placements(traj.q[i]):
                    frame[node].set_transform(T)
                    if np.any(scale != 1.0):
                        frame[node].set_property("scale", "vector3", scale.tolist())
                F = float(traj.force[i, 0])
                T, length = self.arrow(traj.position[i], F)
                frame[f"{ROOT}/force"].set_transform(T)
                frame[f"{ROOT}/force/shaft"].set_property("position", "vector3", [0, length / 2, 0])
                frame[f"{ROOT}/force/shaft"].set_property("scale", "vector3", [1.0, length, 1.0])
                head = 1.0 if F > 0 else 1e-4
                frame[f"{ROOT}/force/head"].set_property(
                    "position", "vector3", [0, length + 0.02, 0]
                )
                frame[f"{ROOT}/force/head"].set_property("scale", "vector3", [head, head, head])
        return anim


def _geometry_object(g: pin.GeometryObject) -> tuple[Any, Any] | None:
    """A meshcat geometry and material for a Pinocchio visual (meshes or primitives)."""
    color = g.meshColor if np.any(np.asarray(g.meshColor) != 0) else np.array([0.8, 0.8, 0.8, 1.0])
    rgb = int(color[0] * 255) << 16 | int(color[1] * 255) << 8 | int(color[2] * 255)
    material = mg.MeshPhongMaterial(
        color=rgb, opacity=float(color[3]), transparent=bool(color[3] < 1)
    )
    path = g.meshPath
    if path and os.path.isfile(path):
        ext = os.path.splitext(path)[1].lower()
        if ext == ".dae":
            return mg.DaeMeshGeometry.from_file(path), material if g.overrideMaterial else None
        if ext == ".stl":
            return mg.StlMeshGeometry.from_file(path), material
        if ext == ".obj":
            return mg.ObjMeshGeometry.from_file(path), material
    shape = g.geometry
    name = type(shape).__name__
    if name == "Box":
        return mg.Box((2 * np.asarray(shape.halfSide)).tolist()), material
    if name == "Sphere":
        return mg.Sphere(float(shape.radius)), material
    if name == "Cylinder":  # turned from z to y by RunScene.corrections
        return mg.Cylinder(2 * float(shape.halfLength), radius=float(shape.radius)), material
    log.warning("visual %s of type %s is not drawn", g.name, name)
    return None


def scene_for(plant: Any, controller: Any, duration: float, samples: int = 200) -> RunScene:
    """The scene of a run about to be simulated: its desired path sampled over ``duration``."""
    ts = np.linspace(0.0, duration, samples)
    path = np.array([controller.motion_ref(t).value for t in ts])
    return RunScene(plant.robot, plant.surface.to_dict(), path, np.zeros((0, 3)))


# ---------------------------------------------------------------------- export
_SEEK = """
(function () {
  function seek() {
    var m = window.location.hash.match(/t=([0-9.eE+-]+)/);
    if (m && viewer.animator) {
      viewer.animator.pause();
      viewer.animator.seek(parseFloat(m[1]));
    }
  }
  seek();
  window.addEventListener("hashchange", seek);
})();
"""


def _html(commands: list[bytes], title: str) -> str:
    js_path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    js = js_path.read_text()
    calls = "\n".join(
        f'viewer.handle_command_bytearray(hnn_bytes("{base64.b64encode(c).decode()}"));'
        for c in commands
    )
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>{js}</script>
<script>
function hnn_bytes(b64) {{
  var s = atob(b64), a = new Uint8Array(s.length);
  for (var i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
  return a;
}}
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{calls}
{_SEEK}
</script>
</body>
</html>
"""


def export_html(traj: Trajectory, path: str | Path, *, fps: int = 30, speed: float = 1.0) -> Path:
    """Write a self-contained HTML page that replays ``traj`` (no server, no network).

    Args:
        traj: A trajectory with robot and surface metadata.
        path: The HTML file to write.
        fps: Animation frames per second of replay time.
        speed: Replay speed (2: twice as fast as simulated time).

    Raises:
        HybridNNError: if the trajectory lacks what the scene needs.
    """
    scene = RunScene.from_trajectory(traj)
    window = _RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    scene.draw_static(vis)
    if len(traj):
        scene.show(vis, traj.q[0], traj.position[0], float(traj.force[0, 0]))
    vis.set_animation(scene.animate(vis, traj, fps=fps, speed=speed), play=True, repetitions=1)
    title = f"hybridnn: {traj.meta.get('case') or 'run'}"
    return atomic_write_text(path, _html(window.commands, title))


# ---------------------------------------------------------------------- live
def _die_with_parent() -> None:  # pragma: no cover - runs in the child
    """Ask Linux to send SIGTERM to this process when its parent dies."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


class MeshcatServer:
    """A meshcat server subprocess that never outlives this process.

    It is started in its own session, tied to the parent with PR_SET_PDEATHSIG on
    Linux (so even a SIGKILL of the parent ends it), and terminated by :meth:`close`
    and at interpreter exit.
    """

    def __init__(self) -> None:
        from meshcat.servers.zmqserver import match_web_url, match_zmq_url

        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "meshcat.servers.zmqserver"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
            start_new_session=True,
            preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
        )
        import atexit

        atexit.register(self.close)
        assert self.proc.stdout is not None
        line = ""
        deadline = time.monotonic() + 30
        while "zmq_url" not in line:
            line = self.proc.stdout.readline().decode().strip()
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.close()
                raise HybridNNError("the meshcat server did not start")
        self.zmq_url = match_zmq_url(line)
        self.web_url = match_web_url(self.proc.stdout.readline().decode().strip())

    def close(self) -> None:
        """Stop the server and free its ports."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


class LiveViewer:
    """A live meshcat view of runs, throttled to ``fps`` frames per second of wall time.

    Use as a context manager; the server stops on exit.
    """

    def __init__(self, fps: float = 30.0, open_browser: bool = False) -> None:
        self.server = MeshcatServer()
        self.vis = meshcat.Visualizer(zmq_url=self.server.zmq_url)
        self.url = self.server.web_url
        self.period = 1.0 / fps
        self._last = -math.inf
        self.scene: RunScene | None = None
        self.frames = 0
        if open_browser:
            self.vis.open()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the server."""
        self.server.close()

    def load(self, scene: RunScene) -> RunScene:
        """Draw a scene's static parts (robot, surface, path, trace, camera)."""
        self.vis[ROOT].delete()
        self.scene = scene
        scene.draw_static(self.vis)
        return scene

    def show(
        self, q: np.ndarray, position: np.ndarray, force: float, *, force_draw: bool = False
    ) -> bool:
        """Draw a state unless the last frame was less than one period ago."""
        now = time.perf_counter()
        if self.scene is None or (not force_draw and now - self._last < self.period):
            return False
        self._last = now
        self.scene.show(self.vis, q, position, force)
        self.frames += 1
        return True

    def replay(self, traj: Trajectory, speed: float = 1.0) -> None:
        """Replay a saved run in (scaled) real time."""
        self.load(RunScene.from_trajectory(traj))
        start = time.perf_counter()
        for i in range(len(traj)):
            due = start + float(traj.t[i]) / speed
            if due - time.perf_counter() > self.period:
                time.sleep(due - time.perf_counter() - self.period / 2)
            self.show(traj.q[i], traj.position[i], float(traj.force[i, 0]))
        if len(traj):
            self.show(traj.q[-1], traj.position[-1], float(traj.force[-1, 0]), force_draw=True)

    def simulation_callback(self, scene: RunScene) -> Any:
        """A :func:`~hybridnn.simulation.simulate` callback that draws the arm as it moves.

        It only reads the state it is given, so a run's numbers are the same with and
        without it; drawing is throttled to the viewer's frame rate of wall time.
        """
        self.load(scene)
        trace: list[np.ndarray] = []
        robot = scene.robot

        def draw(k: int, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray, out: Any) -> None:
            if time.perf_counter() - self._last < self.period:
                return
            position = robot.kinematics(q)[0]
            trace.append(position)
            self.show(q, position, float(F[0]), force_draw=True)
            if len(trace) % 10 == 0:
                scene.draw_trace(self.vis, np.array(trace))

        return draw
