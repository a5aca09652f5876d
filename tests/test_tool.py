"""A tool's mass and centre of mass identified from static wrist-sensor readings."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hybridnn import ConfigurationError, RobotModel
from hybridnn.cli.main import main
from hybridnn.model.tool import identify_tool, tool_wrench

MASS, COM = 1.0, np.array([0.01, -0.02, 0.1])  # a 1 kg tool 10 cm below the flange
F0, T0 = np.array([2.0, -1.0, 0.5]), np.array([0.1, 0.0, -0.05])  # the sensor's offsets


def _readings(noise: float, postures: int = 8) -> tuple[RobotModel, list, list, list]:
    """The panda's flange at random postures; the sensor's readings of the tool there."""
    robot = RobotModel.from_example_robot_data(
        "panda", "panda_link8", "pose", locked_joints=["panda_finger_joint1", "panda_finger_joint2"]
    )
    rng = np.random.default_rng(3)
    qs = [rng.uniform(robot.lower_limits, robot.upper_limits) for _ in range(postures)]
    R = [robot.kinematics(q)[1] for q in qs]
    w = [
        tool_wrench(r, MASS, COM, robot.gravity) + np.r_[F0, T0] + noise * rng.standard_normal(6)
        for r in R
    ]
    return robot, qs, R, w


def test_identification_recovers_the_tool_it_was_made_with() -> None:
    """Exact readings: the tool to 1e-9; with 0.05 N noise: 1 % of its mass, 3 mm."""
    _, _, R, w = _readings(0.0)
    est = identify_tool(R, w, (0.0, 0.0, -9.81))
    assert est.mass == pytest.approx(MASS, rel=1e-9)
    np.testing.assert_allclose(est.com, COM, atol=1e-9)
    np.testing.assert_allclose(est.force_offset, F0, atol=1e-9)
    np.testing.assert_allclose(est.torque_offset, T0, atol=1e-9)
    _, _, R, w = _readings(0.05, postures=12)
    noisy = identify_tool(R, w, (0.0, 0.0, -9.81))
    assert noisy.mass == pytest.approx(MASS, rel=0.01)
    np.testing.assert_allclose(noisy.com, COM, atol=3e-3)
    assert 0.02 < noisy.force_residual < 0.08  # the noise it was made with


def test_postures_that_do_not_tilt_enough_are_refused() -> None:
    """Rotations about the vertical only leave the centre of mass undetermined."""
    R = [np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]) for a in
         (0.0, 1.0, 2.0, 3.0)]  # fmt: skip
    w = [tool_wrench(r, MASS, COM, (0, 0, -9.81)) for r in R]
    with pytest.raises(ConfigurationError, match="do not span space"):
        identify_tool(R, w)
    with pytest.raises(ConfigurationError, match="at least 3 postures"):
        identify_tool(R[:2], w[:2])


def test_identify_tool_command(tmp_path, capsys) -> None:
    """``hybridnn identify-tool FILE`` reads joint positions and readings and prints the tool."""
    _, qs, _, w = _readings(0.0)
    path = tmp_path / "readings.json"
    path.write_text(
        json.dumps(
            {
                "name": "panda",
                "frame": "panda_link8",
                "locked_joints": ["panda_finger_joint1", "panda_finger_joint2"],
                "readings": [
                    {"q": q.tolist(), "wrench": x.tolist()} for q, x in zip(qs, w, strict=True)
                ],
            }
        )
    )
    assert main(["identify-tool", str(path)]) == 0
    out = capsys.readouterr().out
    assert "mass 1 kg, centre of mass [0.010, -0.020, 0.100] m" in out
    assert main(["identify-tool", str(tmp_path / "none.json")]) == 2
