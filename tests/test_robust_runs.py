"""Runs and sweeps refuse bad input before simulating, lose nothing and never mix."""

from __future__ import annotations

import fcntl
import json
import os
import re
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hybridnn import ScenarioError
from hybridnn.cli.main import main
from hybridnn.scenarios.build import load_scenario, run_scenario
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.trajectory import Trajectory
from hybridnn.studies.sweep import Perturbation, read_runs, sweep

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
WALL = str(EXAMPLES / "paper_wall.toml")


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("hybridnn: error:") and "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    return err


@pytest.mark.parametrize(
    "command",
    [
        ["run", WALL, "--duration", "0.05", "-q"],
        ["reproduce", "--case", "known", "--duration", "0.05", "-q"],
        ["sweep", WALL, "--runs", "2", "--duration", "0.05", "-q"],
        ["compare", WALL, "--duration", "0.05", "--controllers", "hybridnn"],
    ],
    ids=["run", "reproduce", "sweep", "compare"],
)
def test_bad_output_folder_refused_before_simulating(tmp_path, capsys, command) -> None:
    """--out below a regular file, or equal to one, is one error line, exit 2, instantly."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for out, needle in ((blocker / "sub", "is a file, not a folder"), (blocker, "is a file")):
        t0 = time.perf_counter()
        assert main([*command, "--out", str(out)]) == 2
        assert time.perf_counter() - t0 < 5.0  # nothing was simulated
        err = _one_error_line(capsys)
        assert "--out" in err and needle in err
    assert blocker.read_text() == "x"


def test_view_html_into_a_folder_refused(tmp_path, capsys) -> None:
    """View --html pointing at a folder is refused before the page is built."""
    traj = run_scenario(load_scenario(WALL), duration=0.05)
    traj.save(tmp_path / "run" / "trajectory.npz")
    assert main(["view", str(tmp_path / "run"), "--html", str(tmp_path)]) == 2
    assert "--html" in _one_error_line(capsys)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["run", WALL, "--duration", "0"], "argument --duration: must be > 0, got 0"),
        (["run", WALL, "--duration", "0.0005"], "--duration 0.0005: shorter than one control"),
        (["reproduce", "--jobs", "-1"], "argument --jobs: must be >= 1, got -1"),
        (["reproduce", "--jobs", "0"], "argument --jobs: must be >= 1, got 0"),
        (["reproduce", "--start-offset", "-1"], "argument --start-offset: must be >= 0"),
        (["sweep", WALL, "--runs", "0"], "argument --runs: must be >= 1"),
        (["compare", WALL, "--duration", "-2"], "argument --duration: must be > 0"),
        (["view", "x", "--speed", "0"], "argument --speed: must be > 0"),
        (
            ["run", WALL, "--set", "controller.lambda=-1"],
            "--set controller.lambda=-1: [controller]",
        ),
    ],
)
def test_options_are_validated_with_their_name(tmp_path, capsys, args, needle) -> None:
    """Each bad option value is one line naming the option; exit 2."""
    assert main([*args, "--out", str(tmp_path / "o")] if args[0] != "view" else args) == 2
    assert needle in _one_error_line(capsys)


def test_link_scales_naming_a_missing_link_refused(tmp_path) -> None:
    """link_scales must name links of the arm even when no nominal model is used."""
    with pytest.raises(ScenarioError, match=r"\[controller\] link_scales .* no link 'nope'"):
        run_scenario(load_scenario(WALL, ["controller.link_scales={nope=2.0}"]), duration=0.05)


def test_metadata_says_what_ran(tmp_path) -> None:
    """After --duration 0.5 the trajectory records 0.5, the overrides and the window used."""
    assert main(["run", WALL, "--duration", "0.5", "--set", "network.hidden=4", "-q",
                 "--out", str(tmp_path)]) == 0  # fmt: skip
    traj = Trajectory.load(tmp_path / "trajectory.npz")
    assert traj.meta["duration"] == 0.5 and traj.meta["scenario"]["duration"] == 0.5
    assert traj.meta["overrides"] == ["network.hidden=4"]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["window_start"] == pytest.approx(0.5 / 3)  # settle 5 s > the run


@pytest.mark.parametrize("content", [b"", b"not a zip", None], ids=["empty", "text", "pickle"])
def test_view_of_a_file_that_is_not_a_run(tmp_path, capsys, content) -> None:
    """A file that is not a trajectory is one line saying what was expected, never
    suggesting allow_pickle.
    """
    path = tmp_path / "x.npz"
    if content is None:
        np.savez(path, meta=np.array([{"a": 1}], dtype=object))
    else:
        path.write_bytes(content)
    assert main(["view", str(path), "--html", str(tmp_path / "p.html")]) == 2
    err = _one_error_line(capsys)
    assert "not a hybridnn trajectory" in err and "expected a trajectory.npz" in err
    assert "pickle" not in err


def test_python_api_errors(tmp_path) -> None:
    """run_scenario takes a path or a Scenario, and refuses anything else clearly."""
    assert run_scenario(WALL, duration=0.01).meta["status"] == "ok"
    with pytest.raises(ScenarioError, match="run_scenario takes a Scenario"):
        run_scenario(3)  # type: ignore[arg-type]


def test_result_files_are_readable_by_others(tmp_path) -> None:
    """metrics.json, trajectory.npz, figures and the HTML export are 0644 (umask 022)."""
    old = os.umask(0o022)
    try:
        assert (
            main(["run", WALL, "--duration", "0.05", "-q", "--out", str(tmp_path)]) == 3
        )  # off target: 0.05 s is too short to reach it
        assert main(["view", str(tmp_path), "--html", str(tmp_path / "p.html")]) == 0
    finally:
        os.umask(old)
    for name in ("metrics.json", "trajectory.npz", "force.png", "p.html"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644, name


def test_figures_of_a_failed_run_say_so(tmp_path) -> None:
    """A failed run's figures carry a red FAILED banner with the reason at the top."""
    from matplotlib.image import imread

    code = main(["run", WALL, "--duration", "0.2", "-q", "--out", str(tmp_path),
                 "--set", "simulation.max_torque=50"])  # fmt: skip
    assert code == 1
    img = imread(tmp_path / "force.png")[:40, :, :3]  # the top band
    red = (img[..., 0] > 0.7) & (img[..., 1] < 0.3) & (img[..., 2] < 0.3)
    assert red.sum() > 50
    ok_dir = tmp_path / "ok"
    assert (
        main(["run", WALL, "--duration", "0.2", "-q", "--out", str(ok_dir)]) == 3
    )  # off target: too short to reach it
    img = imread(ok_dir / "force.png")[:40, :, :3]
    assert ((img[..., 0] > 0.7) & (img[..., 1] < 0.3) & (img[..., 2] < 0.3)).sum() == 0


# ---------------------------------------------------------------------- sweeps
def _sweep(out: Path, runs: int = 4, **kw) -> dict:
    kw.setdefault("duration", 0.05)
    return sweep(WALL, runs, Perturbation(mass=0.1), out, workers=2, progress=False, **kw)


def test_resume_with_other_settings_is_refused(tmp_path) -> None:
    """Resuming into a folder of other settings says what differs; --force-new and --append
    decide; nothing is lost.
    """
    from hybridnn.exceptions import OutputError

    _sweep(tmp_path, duration=0.05)
    with pytest.raises(OutputError, match=r"other settings \(duration 0.05 -> 0.06\)"):
        _sweep(tmp_path, duration=0.06)
    s = _sweep(tmp_path, duration=0.06, force_new=True)
    assert s["runs"] == 4 and len(list(tmp_path.glob("runs.*.jsonl"))) == 1  # kept aside
    s = _sweep(tmp_path, runs=6, duration=0.05, append=True)
    assert s["runs"] == 6


def test_a_second_writer_is_kept_out(tmp_path, capsys) -> None:
    """While one sweep holds the folder's lock, another is refused with a clear line."""
    tmp_path.mkdir(exist_ok=True)
    with (tmp_path / ".lock").open("a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        fh.write("12345")
        fh.flush()
        code = main(["sweep", WALL, "--runs", "2", "--duration", "0.05", "-q",
                     "--out", str(tmp_path)])  # fmt: skip
    assert code == 2
    assert "another sweep (pid 12345) is writing" in _one_error_line(capsys)


def test_torn_last_line_is_dropped_and_redone(tmp_path) -> None:
    """A record cut by a kill mid-append is dropped on resume and that run is redone."""
    _sweep(tmp_path, runs=3)
    path = tmp_path / "runs.jsonl"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:2]) + "\n" + lines[2][:25])  # torn third record
    torn_seed = json.loads(lines[2])["seed"]
    assert len(read_runs(path)) == 2 and path.read_text().endswith("\n")
    s = _sweep(tmp_path, runs=3)
    rows = [json.loads(x) for x in path.read_text().splitlines()]
    assert s["runs"] == 3 and sorted(r["seed"] for r in rows) == [0, 1, 2]
    assert torn_seed in {r["seed"] for r in rows}


@pytest.mark.parametrize(
    ("signum", "code"),
    [(signal.SIGINT, 130), (signal.SIGINT, 130), (signal.SIGTERM, 143)],
    ids=["sigint-1", "sigint-2", "sigterm"],
)
def test_signal_to_the_main_process_stops_the_sweep(tmp_path, signum, code) -> None:
    """SIGINT or SIGTERM to the main process alone stops workers and exits within seconds,
    saying how many runs are kept and how to resume; no worker is left behind.
    """
    out = tmp_path / f"sweep-{signum}-{time.monotonic_ns()}"
    proc = subprocess.Popen(
        [sys.executable, "-m", "hybridnn.cli.main", "sweep", WALL, "--runs", "200",
         "--duration", "0.3", "--workers", "2", "-q", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 90
    while not (out / "runs.jsonl").is_file() or not (out / "runs.jsonl").read_text():
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.1)
    proc.send_signal(signum)
    t0 = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert time.monotonic() - t0 < 15
    assert proc.returncode == code, err
    assert "runs kept in" in err and "run the same command again to resume" in err
    left = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True).stdout
    assert left.strip() == ""
    kept = read_runs(out / "runs.jsonl")
    assert 0 < len(kept) < 200 and len({r["seed"] for r in kept}) == len(kept)


def test_interrupted_run_keeps_its_samples(tmp_path) -> None:
    """SIGINT during a run writes what was simulated and exits 130.

    The signal is sent once the progress bar shows the simulation under way (a line of
    output, not a fixed wait: a loaded machine may take any time to get there).
    """
    proc = subprocess.Popen(
        [sys.executable, "-m", "hybridnn.cli.main", "run", WALL, "--duration", "30",
         "--out", str(tmp_path)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    seen, fd = b"", proc.stderr.fileno()  # type: ignore[union-attr]
    while not re.search(rb"\s[1-9]\d?%\|", seen):  # tqdm's bar past 0 %: simulating
        chunk = os.read(fd, 4096)
        assert chunk, f"the run ended before its progress showed: {seen.decode()[-500:]}"
        seen += chunk
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=120)
    err = (seen + rest).decode()
    assert proc.returncode == 130, err
    assert "interrupted (SIGINT)" in err
    traj = Trajectory.load(tmp_path / "trajectory.npz")
    assert 0 < len(traj) < 30000 and traj.meta["status"] == "failed"


@pytest.mark.parametrize("engine", ["dask", "ray"])
def test_distributed_engines_give_the_local_runs(tmp_path, engine) -> None:
    """A sweep on a local Dask or Ray cluster gives the same runs as local processes."""
    pytest.importorskip("distributed" if engine == "dask" else "ray")
    from hybridnn.studies.executors import make_executor

    local = _sweep(tmp_path / "local", runs=4)
    executor = make_executor(engine, None, 2)
    try:
        remote = _sweep(tmp_path / engine, runs=4, executor=executor)
    finally:
        if executor is not None:
            executor.shutdown()
    assert remote["runs"] == local["runs"] == 4
    a = {r["seed"]: r["force_error_rms"] for r in read_runs(tmp_path / "local" / "runs.jsonl")}
    b = {r["seed"]: r["force_error_rms"] for r in read_runs(tmp_path / engine / "runs.jsonl")}
    assert a == b


def test_finished_sweep_leaves_a_clean_stderr(tmp_path) -> None:
    """A sweep that runs to the end prints no traceback when its workers are stopped."""
    proc = subprocess.run(
        [sys.executable, "-m", "hybridnn.cli.main", "sweep", WALL, "--runs", "6",
         "--duration", "0.05", "--workers", "2", "-q", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0
    assert "Traceback" not in proc.stderr and "Interrupted" not in proc.stderr


def test_a_run_beyond_the_effort_limits_is_never_ok(tmp_path) -> None:
    """With the torques unsaturated, a command beyond the URDF's effort limit stops the run
    as failed, naming the joint; with the default saturation it stays within them.
    """
    sets = ["controller.torque_limit='none'", "robot.q0=[-0.8, 1.6]"]
    traj = run_scenario(load_scenario(WALL, sets), duration=0.2)  # 923 N m first torque...
    assert traj.meta["status"] == "ok"  # ... is within the two-link's 1000 N m
    # A copy of the paper's arm with 100 N m joints.
    urdf = (Path(__file__).resolve().parent.parent / "robots" / "two_link_planar.urdf").read_text()
    (tmp_path / "weak.urdf").write_text(urdf.replace('effort="1000.0"', 'effort="100.0"'))
    scenario = tmp_path / "weak.toml"
    scenario.write_text(
        Path(WALL)
        .read_text()
        .replace('urdf = "two_link_planar"', f'urdf = "{tmp_path / "weak.urdf"}"')
    )
    failed = run_scenario(load_scenario(scenario, ["controller.torque_limit='none'"]), duration=0.2)
    assert failed.meta["status"] == "failed"
    assert "beyond its effort limit 100 N m" in failed.meta["reason"]
    # Saturated at the URDF's (the default), the weak arm cannot hold its force: it presses
    # past the default force bound (1.5 Fd), which stops it; without the bound it runs on,
    # never beyond its effort.
    bounded = compute_metrics(run_scenario(load_scenario(scenario), duration=0.2))
    assert bounded["status"] == "failed" and "beyond its bound 30 N" in bounded["reason"]
    held = run_scenario(load_scenario(scenario, ["simulation.max_force='none'"]), duration=0.2)
    m = compute_metrics(held)
    assert m["status"] != "failed" and np.abs(held.tau).max() <= 100.0 * (1 + 1e-9)
    assert 0.0 < m["saturated_fraction"] <= 1.0


def test_off_target_is_reported_not_ok() -> None:
    """A bounded run far off its target (the nominal model 30 % light) says so and why.

    That is without the force integral (the paper's law); with it, the default, the same
    wrong model is on target.
    """
    sets = ["controller.compensator='nominal'", "controller.mass_scale=0.7"]
    fixed = compute_metrics(run_scenario(load_scenario(WALL, sets), duration=2.0))
    assert fixed["status"] == "ok"
    sets.append("controller.force_integral='none'")
    m = compute_metrics(run_scenario(load_scenario(WALL, sets), duration=2.0))
    assert m["status"] == "off-target"
    assert (
        m["reason"].startswith("force error RMS")
        and "more than 10% of the desired 20 N" in m["reason"]
    )
