"""The meshcat scene of a run about to be simulated (for ``--view``)."""

from __future__ import annotations

import numpy as np

from hybridnn.control.hybrid import HybridController
from hybridnn.reports.scene import RunScene
from hybridnn.simulation.plant import PinocchioPlant


def scene_for(
    plant: PinocchioPlant, controller: HybridController, duration: float, samples: int = 200
) -> RunScene:
    """The scene of a run about to be simulated: its desired path sampled over ``duration``."""
    ts = np.linspace(0.0, duration, samples)
    path = np.array([controller.motion_ref(t).value for t in ts])
    return RunScene(plant.robot, plant.surface.to_dict(), path, np.zeros((0, 3)))
