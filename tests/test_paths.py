"""Desired paths: a line's speed profiles, the cylinder's angle, a height map's grid."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hybridnn.control.feasibility import InfeasibleTaskError, check_path_on_domain
from hybridnn.control.references import Line
from hybridnn.control.speed_profiles import (
    DEFAULT_PROFILES,
    PROFILES,
    ExponentialRamp,
    MinimumJerk,
    Trapezoid,
    speed_profile,
)
from hybridnn.control.surface_path import SurfacePath
from hybridnn.exceptions import ConfigurationError, ScenarioError
from hybridnn.model.curved import Cylinder
from hybridnn.model.heightmap import HeightMap
from hybridnn.scenarios.build import build_scenario, load_scenario
from hybridnn.scenarios.task import scenario_task

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: 1 ms apart (the ramps' ends, the minimum-jerk peak and the stops are among them).
TIMES = np.linspace(0.0, 4.0, 4001)


def _sampled(line: Line) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    refs = [line(t) for t in TIMES]
    d = line.direction
    return (
        np.array([(r.value - line.start) @ d for r in refs]),
        np.array([r.rate @ d for r in refs]),
        np.array([r.accel @ d for r in refs]),
    )


def test_a_line_of_a_given_length_runs_at_its_speed_after_the_ramp() -> None:
    """15 cm at 5 cm/s, 0.2 s ramps: exactly 5 cm/s from 0.2 s to 3.0 s, 15 cm, at rest."""
    line = Line([0.1, 0.2, 0.3], [1.0, 1.0, 0.0], 0.05, 0.2, length=0.15)
    assert isinstance(line.profile, Trapezoid) and line.profile.name == "trapezoid"
    assert line.profile.end_time == pytest.approx(3.2, abs=1e-12)  # L / v + ramp
    s, ds, dds = _sampled(line)
    cruise = (TIMES >= 0.2) & (TIMES <= 3.0)
    assert np.max(np.abs(ds[cruise] - 0.05)) < 1e-9  # the set speed, after the ramp
    assert abs(ds.max() - 0.05) < 1e-9  # never faster
    assert abs(s[-1] - 0.15) < 1e-12 and ds[-1] == 0.0 and dds[-1] == 0.0
    assert abs(dds.max() - 1.5 * 0.05 / 0.2) < 1e-9  # 1.5 v / ramp, at ramp / 2
    assert ds[0] == 0.0 and dds[0] == 0.0  # from rest, the acceleration continuous
    # the rates are the position's derivatives (central differences over 10 us)
    h = 1e-5
    for t in (0.05, 0.1, 0.19, 1.0, 3.05, 3.15):
        ref, plus, minus = line(t), line(t + h), line(t - h)
        d = line.direction
        assert abs((plus.value - minus.value) @ d / (2 * h) - ref.rate @ d) < 1e-9
        assert abs((plus.rate - minus.rate) @ d / (2 * h) - ref.accel @ d) < 1e-8


def test_every_profile_peaks_where_the_docs_say() -> None:
    """Minimum jerk 15 L / (8 T) (15 cm in 3 s: 9.375 cm/s); exponential: v, approached."""
    jerk = Line.to_point([0.0, 0.0, 0.0], [0.15, 0.0, 0.0], 3.0)
    assert isinstance(jerk.profile, MinimumJerk)
    _, ds, _ = _sampled(jerk)
    assert jerk.profile.peak_speed == pytest.approx(0.09375, abs=1e-15)
    assert abs(ds.max() - 0.09375) < 1e-9 and abs(TIMES[np.argmax(ds)] - 1.5) < 1e-9
    endless = Line([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 0.05)
    assert isinstance(endless.profile, ExponentialRamp)
    _, ds, dds = _sampled(endless)
    assert ds.max() < 0.05 and ds[TIMES == 1.0][0] == pytest.approx(0.05 * (1 - np.exp(-5)))
    assert dds[0] == pytest.approx(0.05 / 0.2)  # v / ramp at t = 0
    trapezoid = Line.to_point([0.0, 0.0, 0.0], [0.15, 0.0, 0.0], 3.0, profile="trapezoid")
    _, ds, _ = _sampled(trapezoid)
    assert trapezoid.profile.peak_speed == pytest.approx(0.15 / 2.8, abs=1e-15)
    assert abs(ds.max() - 0.15 / 2.8) < 1e-9 and trapezoid(3.0).value[0] == 0.15


def test_the_defaults_and_the_profiles_named_once() -> None:
    """The default of each form, and what a profile refuses, by name."""
    assert set(DEFAULT_PROFILES.values()) == set(PROFILES)
    assert Line([0, 0, 0], [1, 0, 0], 0.1).profile.name == DEFAULT_PROFILES["endless"]
    assert Line([0, 0, 0], [1, 0, 0], 0.1, length=1.0).profile.name == DEFAULT_PROFILES["length"]
    assert Line([0, 0, 0], [1, 0, 0], 0.1, duration=1.0).profile.name == DEFAULT_PROFILES["time"]
    with pytest.raises(ConfigurationError, match="an exponential ramp .* never reaches"):
        Line([0, 0, 0], [1, 0, 0], 0.1, length=1.0, profile="exponential")
    with pytest.raises(ConfigurationError, match=r"length 0.01 m is shorter than the two ramps"):
        Line([0, 0, 0], [1, 0, 0], 0.1, 0.2, length=0.01)
    with pytest.raises(ConfigurationError, match="profile must be one of exponential, trapezoid"):
        speed_profile("linear", speed=0.1)
    peak = Line([0, 0, 0], [1, 0, 0], 0.1, length=0.3, profile="minimum-jerk").profile
    assert peak.peak_speed == pytest.approx(0.1) and peak.end_time == pytest.approx(5.625)


def test_a_scenario_line_takes_a_length_and_a_profile() -> None:
    """``[motion] length``: the paper's wall, 10 cm up at 10 cm/s, stops 10 cm from its start."""
    sets = ["motion.type='line'", "motion.direction=[0, 1]", "motion.speed=0.1"]
    base = load_scenario(EXAMPLES / "paper_wall.toml", [*sets, "motion.length=0.1"])
    task = scenario_task(base)
    start = task.motion(0.0).value
    assert np.allclose(task.motion(5.0).value - start, [0.0, 0.1], atol=1e-12)
    assert abs(task.motion(0.6).rate[1] - 0.1) < 1e-12
    with pytest.raises(ScenarioError, match=r"\[motion\] length .* give length with direction"):
        load_scenario(
            EXAMPLES / "paper_wall.toml",
            ["motion.type='line'", "motion.end=[0.61, 0.2]", "motion.time=2.0", "motion.length=1"],
        )
    with pytest.raises(ScenarioError, match=r"\[motion\] profile = 'linear': allowed: "):
        load_scenario(EXAMPLES / "paper_wall.toml", [*sets, "motion.profile='linear'"])


@pytest.mark.parametrize(
    ("axis", "zero", "ninety"),
    [
        ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        ([0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]),
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.6, 0.8], [0.0, -0.8, 0.6], [1.0, 0.0, 0.0]),
    ],
)
def test_a_cylinders_angle_zero_is_its_top_for_every_axis(axis, zero, ninety) -> None:
    """Angle 0: world +z across the axis (a vertical axis: +x); 90 deg: the axis x that."""
    point = np.array([0.4, -0.1, 0.3])
    pipe = Cylinder(point, axis, 0.1, 1e4)
    np.testing.assert_allclose(
        pipe.surface_point(np.zeros(2)) - point, 0.1 * np.array(zero), atol=1e-15
    )
    np.testing.assert_allclose(
        pipe.surface_point(np.array([np.pi / 2, 0.0])) - point, 0.1 * np.array(ninety), atol=1e-15
    )
    np.testing.assert_allclose(pipe.anchor, point + 0.1 * np.array(zero), atol=1e-15)
    np.testing.assert_allclose(pipe.normal_at(pipe.anchor), -np.array(zero), atol=1e-15)


def test_the_pipe_example_starts_on_top() -> None:
    """ur5_pipe_helix's angle 0 is the pipe's top: the path starts 0.1 m above the axis."""
    task = scenario_task(load_scenario(EXAMPLES / "ur5_pipe_helix.toml"))
    np.testing.assert_allclose(task.path_start, [0.45, -0.1, 0.3], atol=1e-12)
    np.testing.assert_allclose(task.motion(0.0).rate, 0.0, atol=1e-15)
    assert task.motion(1.0).rate[0] > 0.0  # around the pipe toward +x (axis along +y)


def _bump() -> HeightMap:
    return HeightMap(np.zeros((21, 21)), 0.02, (0.15, -0.2), 1e4)


def test_a_height_map_path_is_refused_where_it_leaves_the_grid() -> None:
    """The path y = -0.08 + 0.05 s(t) reaches the edge y = 0.2 at s = 5.6: t = 5.800 s."""
    path = SurfacePath(_bump(), [0.35, -0.08], [0.0, 0.05], 0.2)
    check_path_on_domain(path, _bump(), 5.7)  # still over the grid: no error
    with pytest.raises(InfeasibleTaskError) as info:
        check_path_on_domain(path, _bump(), 6.0)
    assert str(info.value) == (
        "the desired path leaves the surface at t = 5.800 s, at [0.35, 0.2, 0.0] m, off the "
        "height map's grid (x 0.15 .. 0.55 m, y -0.2 .. 0.2 m); shorten the path (its "
        "duration or speed) or move it, or extend the surface"
    )
    assert info.value.param == "motion"


def test_a_height_map_run_past_its_grid_is_refused_before_it_runs() -> None:
    """The xarm7 bump example run 6.5 s instead of 3: refused, naming the time and point."""
    scenario = load_scenario(EXAMPLES / "xarm7_heightmap_bump.toml")
    with pytest.raises(
        ScenarioError, match=r"leaves the surface at t = 5\.800 s, at \[0\.35, 0\.2, "
    ):
        build_scenario(scenario, 6.5)
