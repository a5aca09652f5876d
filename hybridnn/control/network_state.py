"""A controller whose adaptive state is its network's weights: the state hooks, delegated.

[`Controller`][hybridnn.control.interface.Controller]'s hooks for an adaptive state
(``get_state``, ``set_state``, ``constrain_state``, ``advance``, ``monitor``) for a
controller with an optional ``network`` ([`Network`][hybridnn.control.network.Network]):
the weights ``W`` then ``V``, the tuning law's integration, the norm bound.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hybridnn.control.interface import Controller
from hybridnn.control.network import Network
from hybridnn.model.robot import RobotModel


class NetworkState(Controller):
    """The state hooks of a controller with ``self.network`` (None: no adaptive state)."""

    network: Network | None
    robot: RobotModel

    def learned(self) -> dict[str, Any]:
        """The network's weights and the arm they were learned on (empty without one)."""
        if self.network is None:
            return {}
        return {"joint_names": list(self.robot.joint_names), **self.network.learned()}

    def get_state(self) -> np.ndarray:
        """The network's weights, ``W`` then ``V`` (empty without a network)."""
        return self.network.get_state() if self.network is not None else super().get_state()

    def set_state(self, state: np.ndarray) -> None:
        """Set the network's weights from `get_state`'s layout (no norm bound).

        Raises:
            ShapeError: for a vector of the wrong size.
        """
        if self.network is None:
            super().set_state(state)
        else:
            self.network.set_state(state)

    def constrain_state(self) -> None:
        """The network's norm bound (``max_norm``), if it has one."""
        if self.network is not None:
            self.network.project()

    def advance(self, rate: np.ndarray, dt: float) -> None:
        """``weights += dt * rate`` (Eq. 38 integrated by its owner), then the norm bound."""
        if self.network is not None:
            self.network.advance(rate, dt)

    def monitor(self) -> dict[str, float]:
        """The Frobenius norms of ``W`` and ``V`` (none without a network)."""
        if self.network is None:
            return {}
        w, v = self.network.norms
        return {"weight_norm_W": w, "weight_norm_V": v}
