"""The meshcat scene of a run about to be simulated (for ``--view``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from hybridnn.control.hybrid import HybridController
from hybridnn.reports.scene import RunScene
from hybridnn.simulation.plant import Plant


def scene_for(
    plant: Plant,
    controller: HybridController,
    duration: float,
    samples: int = 200,
    workpiece: dict[str, Any] | None = None,
) -> RunScene:
    """The scene of a run about to be simulated: its desired path sampled over ``duration``.

    The arm is the controller's model (its kinematics are the plant's), the surface the
    plant's; ``workpiece`` the solid its links are checked against (a
    [`Workpiece`][hybridnn.model.workpiece.Workpiece]'s ``to_dict``; default: the surface's
    with the default keys).
    """
    ts = np.linspace(0.0, duration, samples)
    path = np.array([controller.motion_ref(t).value for t in ts])
    surface = plant.describe()["surface"]
    return RunScene(controller.robot, surface, path, np.zeros((0, 3)), workpiece=workpiece)
