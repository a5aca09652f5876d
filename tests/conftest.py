"""Shared fixtures: the arms used across the tests, loaded once per session."""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np
import pytest

from hybridnn import RobotModel, three_link_planar, two_link_planar

#: example-robot-data arms and the options that make them a plain arm.
ERD_ARMS = {
    "panda": dict(
        frame="panda_hand_tcp", locked_joints=["panda_finger_joint1", "panda_finger_joint2"]
    ),
    "ur5": dict(frame="tool0"),
    "xarm7": dict(frame="link_eef"),
    "z1": dict(frame="gripperMover", locked_joints=["jointGripper"]),
    "kinova": dict(frame="j2s6s200_end_effector"),
}


@pytest.fixture(scope="session")
def two_link() -> RobotModel:
    return two_link_planar()


@pytest.fixture(scope="session")
def three_link() -> RobotModel:
    return three_link_planar()


_erd_cache: dict[tuple[str, str], RobotModel] = {}


def erd_arm(name: str, task: str = "position") -> RobotModel:
    """An example-robot-data arm, cached across tests."""
    key = (name, task)
    if key not in _erd_cache:
        _erd_cache[key] = RobotModel.from_example_robot_data(name, task=task, **ERD_ARMS[name])
    return _erd_cache[key]


def random_state(robot: RobotModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A seeded random state: up to 1.5 rad from the reference posture, |q'| <= 1.5 rad/s."""
    q = robot.integrate(robot.reference_configuration, rng.uniform(-1.5, 1.5, robot.nv))
    v = rng.uniform(-1.5, 1.5, robot.nv)
    return q, v


@pytest.fixture(scope="session")
def lib():  # type: ignore[no-untyped-def]
    """The compiled core, built at install (`pip install .`); skipped where it is not."""
    from hybridnn import core

    loaded = core.load()
    if loaded is None:
        pytest.skip("the compiled core is not built (or HYBRIDNN_CORE=0)")
    return loaded


def counted_while(work: Callable[[], object]) -> int:
    """How far another thread counts in Python while ``work`` runs (0: the GIL held)."""
    done, counted = threading.Event(), [0]

    def count() -> None:
        while not done.is_set():
            counted[0] += 1

    other = threading.Thread(target=count)
    other.start()
    before = counted[0]
    try:
        work()
    finally:
        done.set()
        other.join()
    return counted[0] - before
