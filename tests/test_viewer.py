"""The meshcat viewer: offline HTML export rendered in headless Chromium, live view."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hybridnn.cli.main import main
from hybridnn.reports.html_export import export_html
from hybridnn.reports.live import LiveViewer
from hybridnn.reports.scene import RunScene
from hybridnn.scenarios.paper import build_case, run_case
from hybridnn.simulation.loop import simulate
from hybridnn.simulation.trajectory import Trajectory
from hybridnn.studies.viewing import scene_for

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
#: Headless Chromium with nothing that reaches for the network or a GPU.
HEADLESS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--disable-sync",
)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> tuple[Trajectory, Path]:
    traj = run_case("known", duration=2.0, mode="sampled")
    path = tmp_path_factory.mktemp("view") / "trajectory.npz"
    traj.save(path)
    return traj, path


def test_export_is_self_contained_and_deterministic(short_run, tmp_path) -> None:
    """The page inlines meshcat's JavaScript, loads nothing from the network, and is stable."""
    traj, _ = short_run
    a = export_html(traj, tmp_path / "a.html").read_text()
    b = export_html(Trajectory.load(short_run[1]), tmp_path / "b.html").read_text()
    assert a == b
    assert "MeshCat.Viewer" in a and len(a) > 500_000
    head, rest = a.split("<script>", 1)
    _, markup = rest.split("</script>", 1)  # drop the inlined meshcat library itself
    assert "src=" not in head + markup and "fetch(" not in markup  # nothing loaded at run time


def test_scene_has_robot_surface_path_and_arrow(short_run) -> None:
    """The scene holds the arm's visuals, the surface slab, the desired path and the arrow."""
    traj, _ = short_run
    scene = RunScene.from_trajectory(traj)
    assert len(scene.nodes) >= 5  # base, two bars, two masses
    T, length = scene.arrow(traj.position[-1], float(traj.force[-1, 0]))
    assert length == pytest.approx(0.2, rel=1e-3)  # 20 N at 0.01 m/N
    np.testing.assert_allclose(T[:3, 1], [1.0, 0.0, 0.0], atol=1e-12)  # along the normal
    placements = scene.placements(traj.q[0])
    tip = [T for node, T, _ in placements if node.endswith("link2_1")][0]  # mass sphere
    np.testing.assert_allclose(tip[:3, 3], traj.position[0], atol=1e-9)


def _screenshot(html: Path, t: float, out: Path) -> np.ndarray:
    from matplotlib.image import imread

    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        cmd = [
            CHROMIUM,
            *HEADLESS,
            f"--user-data-dir={profile}",
            f"--screenshot={out}",
            "--window-size=1024,768",
            "--virtual-time-budget=5000",
            f"file://{html}#t={t}",
        ]
        subprocess.run(cmd, check=True, capture_output=True, timeout=180)
    return imread(out)[:, :, :3]


def _orange(img: np.ndarray) -> np.ndarray:
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 0.75) & (g > 0.3) & (g < 0.7) & (b < 0.3)


def _blue(img: np.ndarray) -> np.ndarray:
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (b > r + 0.2) & (b > g + 0.05)


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on this machine (.ci/run installs it)")
def test_html_replay_renders_in_chromium(short_run, tmp_path) -> None:
    """Headless Chromium draws the arm and the surface; two replay times differ."""
    traj, _ = short_run
    html = export_html(traj, tmp_path / "run.html")
    early = _screenshot(html, 0.1, tmp_path / "early.png")
    late = _screenshot(html, 1.9, tmp_path / "late.png")
    assert early.shape == (768, 1024, 3)
    for img in (early, late):
        assert _orange(img).sum() > 200, "arm (orange masses) not drawn"
        assert _blue(img).sum() > 5000, "surface (translucent blue slab) not drawn"
    moved = np.abs(early - late).max(axis=2) > 0.1
    assert moved.sum() > 500, "the arm did not move between the two replay times"
    ys_early = np.nonzero(_orange(early))[0].mean()
    ys_late = np.nonzero(_orange(late))[0].mean()
    assert abs(ys_early - ys_late) > 5  # the tip slid up the wall: the masses moved on screen


#: How long a screenshot may take to show the scene on a loaded machine: a bound on a
#: wait for the scene, not a wait itself (a test returns as soon as the scene is drawn).
SCENE_TIMEOUT = 180.0


def _cdp_screenshot(url: str, out: Path, drawn: Any) -> np.ndarray:
    """Open ``url`` in headless Chromium and screenshot it over DevTools once ``drawn``.

    Screenshots are taken one after another until ``drawn(image)`` holds (meshcat's
    websocket delivers the scene when the machine gets to it), at most
    :data:`SCENE_TIMEOUT` seconds; the last one is returned either way.
    """
    import asyncio
    import base64
    import json
    import re
    import urllib.request

    from matplotlib.image import imread
    from tornado.websocket import websocket_connect

    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        proc = subprocess.Popen(
            [
                CHROMIUM,
                *HEADLESS,
                "--remote-debugging-port=0",
                "--remote-allow-origins=*",
                f"--user-data-dir={profile}",
                "--window-size=1024,768",
                url,
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            port = None
            assert proc.stderr is not None
            for line in proc.stderr:  # "DevTools listening on ws://127.0.0.1:PORT/..."
                m = re.search(r"ws://127\.0\.0\.1:(\d+)/", line)
                if m:
                    port = int(m.group(1))
                    break
            assert port is not None, "chromium did not open its DevTools port"
            deadline = time.monotonic() + SCENE_TIMEOUT
            pages: list[dict[str, Any]] = []
            while not pages and time.monotonic() < deadline:  # until the page is open
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
                    pages = [p for p in json.load(r) if p["type"] == "page"]
            assert pages, "chromium opened no page"

            async def shoot() -> str:
                ws = await websocket_connect(pages[0]["webSocketDebuggerUrl"])
                ws.write_message(json.dumps({"id": 1, "method": "Page.captureScreenshot"}))
                while True:
                    msg = json.loads(await ws.read_message())
                    if msg.get("id") == 1:
                        ws.close()
                        return msg["result"]["data"]

            while True:  # each screenshot is itself a round trip to the renderer
                out.write_bytes(base64.b64decode(asyncio.run(shoot())))
                if drawn(imread(out)[:, :, :3]) or time.monotonic() > deadline:
                    break
        finally:
            proc.kill()
            proc.wait()
    return imread(out)[:, :, :3]


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on this machine (.ci/run installs it)")
def test_live_view_renders_in_chromium(short_run, tmp_path) -> None:
    """The URL that `hybridnn view RUN` prints shows the framed scene (arm and surface) in
    headless Chromium once the scene is loaded; the command's server stops with it.
    """
    _, path = short_run
    proc = subprocess.Popen(
        [sys.executable, "-m", "hybridnn.cli.main", "view", str(path), "--speed", "4"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        url = None
        for line in proc.stdout:
            if line.startswith("meshcat viewer: "):
                url = line.split(": ", 1)[1].strip()
            if line.startswith("replayed"):  # the scene is loaded and drawn once
                break
        assert url is not None and url.startswith("http://127.0.0.1:")
        img = _cdp_screenshot(url, tmp_path / "live.png", drawn=lambda im: _orange(im).sum() > 200)
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    assert img.shape[1] == 1024 and img.shape[0] > 500  # the window less its frame
    assert _orange(img).sum() > 200, "arm (orange masses) not drawn"
    assert _blue(img).sum() > 5000, "surface (translucent blue slab) not drawn"


def test_saved_run_scene_frames_its_configurations(short_run) -> None:
    """The scene of a saved run frames the arm in the run's configurations, not only in the
    reference posture (the camera regression of RunScene.from_trajectory).
    """
    traj, _ = short_run
    scene = RunScene.from_trajectory(traj)
    assert len(scene.configurations) > 10
    np.testing.assert_array_equal(scene.configurations[0], traj.q[0])
    np.testing.assert_array_equal(scene.configurations[-1], traj.q[-1])
    assert not np.allclose(scene.configurations[0], scene.robot.reference_configuration)


def test_live_view_does_not_change_the_run_and_cleans_up() -> None:
    """A run drawn live gives the same numbers as without the view, plays no faster than
    real time, and its server stops.
    """
    plant, ctrl, q0 = build_case("nn")
    ref = simulate(plant, ctrl, 0.3, q0, mode="sampled")
    with LiveViewer(fps=1000.0) as viewer:
        callback = viewer.simulation_callback(scene_for(plant, ctrl, 0.3))
        t0 = time.perf_counter()
        seen = simulate(plant, ctrl, 0.3, q0, mode="sampled", callback=callback)
        assert time.perf_counter() - t0 >= 0.299  # played at real time, not faster
        proc = viewer.server.proc
        assert viewer.frames > 10
        assert viewer.url.startswith("http://127.0.0.1:")
    assert proc.poll() is not None  # the server process is gone
    np.testing.assert_array_equal(ref.force, seen.force)
    np.testing.assert_array_equal(ref.q, seen.q)


def test_cli_view_html(short_run, tmp_path, capsys) -> None:
    """Hybridnn view RUN --html FILE writes the page; a missing run is a clean error."""
    _, path = short_run
    assert main(["view", str(path.parent), "--html", str(tmp_path / "p.html")]) == 0
    assert (tmp_path / "p.html").stat().st_size > 500_000
    assert main(["view", str(tmp_path / "nothing")]) == 2
    assert "no trajectory at" in capsys.readouterr().err


def test_no_meshcat_server_left() -> None:
    """A viewer's server is this process's child while open, and gone once closed (nor is
    any other server started by these tests still running).
    """
    with LiveViewer(fps=30.0) as viewer:
        proc = viewer.server.proc
        assert _is_child_of(proc.pid, os.getpid())  # what the check below looks for
    assert proc.poll() is not None
    out = subprocess.run(
        ["pgrep", "-f", "meshcat.servers.zmqserver"], capture_output=True, text=True
    )
    mine = [p for p in out.stdout.split() if p and _is_child_of(int(p), os.getpid())]
    assert mine == []


def _is_child_of(pid: int, parent: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text().split()
    except OSError:
        return False
    return int(stat[3]) == parent


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on this machine (.ci/run installs it)")
def test_html_replay_says_when_webgl_is_missing(short_run, tmp_path) -> None:
    """Chromium without WebGL shows the page's message instead of a blank page."""
    traj, _ = short_run
    html = export_html(traj, tmp_path / "run.html")
    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        cmd = [
            CHROMIUM,
            *[f for f in HEADLESS if f != "--enable-unsafe-swiftshader"],
            "--disable-3d-apis",
            f"--user-data-dir={profile}",
            "--virtual-time-budget=5000",
            "--dump-dom",
            f"file://{html}",
        ]
        dom = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=180).stdout
    assert 'id="hnn-no-webgl"' in dom and "This replay needs WebGL" in dom


@pytest.mark.parametrize("example", ["panda_sphere_polish", "xarm7_heightmap_bump"])
def test_a_curved_surface_is_drawn_and_its_arrow_follows_the_normal(example, tmp_path) -> None:
    """The sphere (or height map) is the scene's surface; the arrow is along the local normal."""
    from hybridnn.scenarios.build import load_scenario, run_scenario

    scenario = load_scenario(
        Path(__file__).resolve().parent.parent / "examples" / f"{example}.toml"
    )
    traj = run_scenario(scenario, duration=0.3)
    scene = RunScene.from_trajectory(traj)
    assert scene.curved is not None and type(scene.curved).__name__ in ("Sphere", "HeightMap")
    x = traj.position[-1]
    T, _ = scene.arrow(x, float(traj.force[-1, 0]))
    np.testing.assert_allclose(T[:3, 1], scene.curved.local(x).normal, atol=1e-12)
    if CHROMIUM is not None:
        html = export_html(traj, tmp_path / "run.html")
        img = _screenshot(html, 0.2, tmp_path / "shot.png")
        assert _blue(img).sum() > 5000, "the curved surface is not drawn"
