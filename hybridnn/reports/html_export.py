"""A self-contained HTML page that replays a run: no server, no network, deterministic.

meshcat's JavaScript (from the installed package) is inlined with the scene's commands,
which run synchronously in a fixed order with sequential object UUIDs, so the same run
always gives the same page; ``page.html#t=2.5`` opens paused at t = 2.5 s.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any

import meshcat
import umsgpack

from hybridnn.files import atomic_write_text
from hybridnn.reports.scene import RunScene
from hybridnn.simulation.trajectory import Trajectory


class _RecordingWindow:
    """A meshcat window that keeps every command, with sequential object UUIDs.

    meshcat's random UUIDs are replaced so that the same run always gives the same page.
    """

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


#: What the page shows where the browser has no WebGL (it draws nothing without it).
_NO_WEBGL = (
    '<p id="hnn-no-webgl" style="font: 16px sans-serif; margin: 2em; max-width: 40em">'
    "This replay needs WebGL, which this browser does not provide (it may be disabled, "
    "or the machine has no GPU driver). Enable WebGL in the browser's settings; for "
    "headless Chromium, add <code>--enable-unsafe-swiftshader</code> (a software "
    "renderer).</p>"
)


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
function hnn_webgl() {{
  try {{
    var c = document.createElement("canvas");
    return !!(window.WebGLRenderingContext && (c.getContext("webgl2") || c.getContext("webgl")));
  }} catch (e) {{ return false; }}
}}
if (!hnn_webgl()) {{
  document.getElementById("meshcat-pane").innerHTML = {json.dumps(_NO_WEBGL)};
}} else {{
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{calls}
{_SEEK}
}}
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
        scene.show(vis, traj.q[0], traj.position[0], traj.force[0])
    vis.set_animation(scene.animate(vis, traj, fps=fps, speed=speed), play=True, repetitions=1)
    title = f"hybridnn: {traj.meta.get('case') or 'run'}"
    return atomic_write_text(path, _html(window.commands, title))
