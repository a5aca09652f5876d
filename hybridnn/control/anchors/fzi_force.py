"""The FZI cartesian force controller: the net of the sensed and the target wrench, driven to zero.

Ported from fzi-forschungszentrum-informatik/cartesian_controllers,
``cartesian_force_controller/src/cartesian_force_controller.cpp`` (``computeForceError``:
the sensor's wrench plus the target wrench, in the base frame) with the gains of
``cartesian_force_controller/README.md`` and ``cartesian_controller_simulation/config/
controller_manager.yaml`` (``p`` 0.05 on the translations, 1.5 on the rotations, no ``d``,
``error_scale`` 0.5), on the forward-dynamics solver of
[`forward_dynamics`][hybridnn.control.anchors.forward_dynamics].

The error is ``e = -w + N^T Fd``: the sensor reads the surface on the tool (``-w``, ``w``
the wrench the tool exerts), and the target wrench is the desired force along the
normals. The virtual arm comes to rest where ``J^T f = 0``, so where ``e = 0``: the force
is ``Fd`` exactly, at any surface stiffness. The controller has no motion target: "there
is no error reduction on axes orthogonal to the published target wrench" (its README), so
the tool does not follow the path.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnn.control.anchors.forward_dynamics import ForwardDynamicsController
from hybridnn.control.interface import Measurement

#: The README's proportional gains (x, y, z, rx, ry, rz).
P_GAINS = (0.05, 0.05, 0.05, 1.5, 1.5, 1.5)


class CartesianForceController(ForwardDynamicsController):
    """FZI's force controller: ``f = error_scale p (-w + N^T Fd)`` on the virtual arm.

    Extra args (keywords): ``p_gains`` (``P_GAINS``), ``d_gains`` (0), and those of
    [`ForwardDynamicsController`][hybridnn.control.anchors.forward_dynamics.ForwardDynamicsController].
    """

    name = "fzi-force"

    def __init__(
        self,
        *args: Any,
        p_gains: npt.ArrayLike = P_GAINS,
        d_gains: npt.ArrayLike = 0.0,
        **kwargs: Any,
    ) -> None:
        """See the class and its base's arguments."""
        super().__init__(*args, p_gains=p_gains, d_gains=d_gains, **kwargs)

    def error(
        self, t: float, position: np.ndarray, rotation: np.ndarray, measurement: Measurement
    ) -> np.ndarray:
        """The sensor's wrench plus the target wrench ``-w + N^T Fd`` ``(m,)``."""
        return -self.wrench(measurement) + self.desired_wrench(self.force_ref(t).value)
