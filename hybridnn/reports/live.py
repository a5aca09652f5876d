"""The live meshcat view: a server that never outlives this process, and a throttled viewer."""

from __future__ import annotations

import ctypes
import math
import os
import signal
import subprocess
import sys
import time
from typing import Any

import meshcat
import numpy as np

from hybridnn.exceptions import HybridNNError
from hybridnn.reports.scene import ROOT, RunScene
from hybridnn.simulation.trajectory import Trajectory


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
    Linux (so even a SIGKILL of the parent ends it), and terminated by
    [`close`][hybridnn.reports.live.MeshcatServer.close] and at interpreter exit.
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

    def wait(self) -> None:
        """Keep the viewer open until Ctrl-C (or SIGTERM), then stop the server."""
        try:
            while self.server.proc.poll() is None:
                signal.pause()
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def load(self, scene: RunScene) -> RunScene:
        """Draw a scene's static parts (robot, surface, path, trace, camera)."""
        self.vis[ROOT].delete()
        self.scene = scene
        scene.draw_static(self.vis)
        return scene

    def show(
        self,
        q: np.ndarray,
        position: np.ndarray,
        force: float | np.ndarray,
        *,
        force_draw: bool = False,
    ) -> bool:
        """Draw a state unless the last frame was less than one period ago.

        ``force`` is one value per plane, or a number.
        """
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
            self.show(traj.q[i], traj.position[i], traj.force[i])
        if len(traj):
            self.show(traj.q[-1], traj.position[-1], traj.force[-1], force_draw=True)

    def simulation_callback(self, scene: RunScene, *, realtime: bool = True) -> Any:
        """A `simulate` callback that draws the arm as it moves.

        It only reads the state it is given, so a run's numbers are the same with and
        without it; drawing is throttled to the viewer's frame rate of wall time. With
        ``realtime``, a run faster than real time waits for the wall clock, so it plays
        at the speed the arm would move (a slower run is not sped up).
        """
        self.load(scene)
        trace: list[np.ndarray] = []
        robot = scene.robot
        start: list[float] = []

        def draw(k: int, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray, out: Any) -> None:
            if realtime:
                now = time.perf_counter()
                if not start:
                    start.append(now - t)
                ahead = start[0] + t - now
                if ahead > 0.0:
                    time.sleep(ahead)
            if time.perf_counter() - self._last < self.period:
                return
            position = robot.kinematics(q)[0]
            trace.append(position)
            self.show(q, position, F, force_draw=True)
            if len(trace) % 10 == 0:
                scene.draw_trace(self.vis, np.array(trace))

        return draw
