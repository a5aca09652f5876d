"""A surface the controller knows only roughly: its normal estimated online from the wrench.

The controller is told a plane (say the tangent plane at the start); the true surface
curves away from it, or sits elsewhere. With a 6-axis sensor it measures the force ``f``
the tool exerts on the surface: without friction it lies along the true normal; Coulomb
friction adds a drag ``-mu F t`` along the tool's slip ``t``. While the tool slides on
the surface its velocity, less its loading ``F' / k`` along the normal, lies along the true
surface: the normal has nothing along ``t = s / |s|``, ``s = x' - (F' / k) n``, and the drag
everything, so, in contact and sliding,

    f_n = f - (f . t) t,    n_meas = f_n / |f_n|

and the estimate follows it through a first-order filter of time constant ``tau``
(renormalised), the measured force being ``F = f . n``. The estimate is held while the
slip is slower than ``min_speed`` or mostly along the normal (``|t . n| >= SLIDING``: the
drag's direction is then unknown), and out of contact (below ``min_force``). The
normal's rate is not estimated (``H = 0``: the law takes ``K`` as constant over a step,
the paper's Assumption). The estimate needs the
6-axis wrench (the normal force alone says nothing of the direction) and a slip: at rest
the drag's direction is unknown and the estimate waits. It lags the normal by about
``tau`` times its rate (``mu F`` times that angle of force error with friction), and it
fails where the normal turns faster than ``tau`` follows, or far from the told plane (the
path, given on it, is lifted along its normal: [`EstimatedNormal.lift`][]).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hybridnn._checks import positive
from hybridnn.control.interface import Measurement
from hybridnn.control.references import Reference
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.curved import CurvedSurface
from hybridnn.model.surface import PlaneSurface

#: The tool slides (its velocity gives the slip's direction) while ``|t . n|`` is below this.
SLIDING = 0.5


class EstimatedNormal(CurvedSurface):
    """The surface as the controller estimates it: ``told``'s plane, its normal tracked.

    Args:
        told: The plane the controller is told (its point, normal, stiffness).
        tau: The estimate's time constant [s].
        min_force: Below this measured force [N] the estimate is held.
        min_speed: Below this tool speed [m/s] the friction is not removed.
    """

    def __init__(
        self,
        told: PlaneSurface,
        tau: float = 0.05,
        min_force: float = 1.0,
        min_speed: float = 1e-3,
    ) -> None:
        """Start from the plane it is told."""
        self.told = told
        self.stiffness = told.stiffness
        self.anchor = told.point
        self.tau = positive(tau, "tau")
        self.min_force = positive(min_force, "min_force")
        self.min_speed = positive(min_speed, "min_speed")
        self.reset()

    def reset(self) -> None:
        """Back to the plane it was told."""
        self.normal = self.told.normal.copy()
        self.depth: float | None = None  # F / k in contact, else the told plane's
        self._last: float | None = None  # the last sample's force (its rate: the loading)

    def tangent(self) -> PlaneSurface:
        """The told plane (where one plane is needed before the run)."""
        return self.told

    def geometry(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """``(d, n, 0)``: the depth from the force, the estimated normal, no known rate."""
        d = self.told.penetration(x) if self.depth is None else self.depth
        return d, self.normal, np.zeros((3, 3))

    def observe(self, measurement: Measurement, velocity: np.ndarray, period: float) -> Measurement:
        """Update the estimate from a sample; the measurement with ``F = f . n``.

        Raises:
            ConfigurationError: for a measurement without a wrench (no 6-axis sensor).
        """
        w = measurement.wrench
        if w is None:
            raise ConfigurationError(
                "an estimated normal needs a 6-axis sensor's wrench ([faults] wrench_sensor)",
                param="wrench_sensor",
            )
        f = np.asarray(w[:3], dtype=float)
        if not np.all(np.isfinite(f)):
            return measurement  # a bad sample: the guard holds it
        # The tool's velocity less its loading along the normal (F' / k): its slip.
        F_now = max(float(np.asarray(w[:3]) @ self.normal), 0.0)
        rate = 0.0 if self._last is None else (F_now - self._last) / period
        self._last = F_now
        slip = velocity - rate / self.stiffness * self.normal
        speed = float(np.linalg.norm(slip))
        t = slip / speed if speed > self.min_speed else slip
        sliding = speed > self.min_speed and abs(float(t @ self.normal)) < SLIDING
        # Sliding: x' is along the true surface, so the normal has nothing along it and the
        # drag everything: f - (f . t) t = F n exactly. Otherwise the drag is unknown: held.
        f = f - (f @ t) * t
        if sliding and float(f @ self.normal) > self.min_force:
            alpha = 1.0 - math.exp(-period / self.tau)
            n = self.normal + alpha * (f / np.linalg.norm(f) - self.normal)
            self.normal = n / np.linalg.norm(n)
        F = max(float(np.asarray(w[:3]) @ self.normal), 0.0)
        self.depth = F / self.stiffness if F > 0.0 else None
        return measurement._replace(force=np.array([F]))

    def lift(self, ref: Reference, x: np.ndarray) -> Reference:
        """The desired path, given on the told plane, lifted onto the estimated tangent plane.

        The point ``xd + s n0`` (``n0`` the told normal) in the tangent plane through ``x``,
        ``s = ((x - xd) . n) / (n0 . n)``, and the rates lifted the same way: the tool's
        position seen along ``n0`` follows the path while the force acts along ``n``, and
        the position loop does not chase the told plane into the surface.
        """
        n, n0 = self.normal, self.told.normal
        along = float(n0 @ n)
        if along < 0.1:  # the estimate has turned too far from the told plane to lift onto
            return ref
        value = ref.value + ((x - ref.value) @ n) / along * n0
        rate = ref.rate - (ref.rate @ n) / along * n0
        accel = ref.accel - (ref.accel @ n) / along * n0
        return Reference(value, rate, accel)

    def to_dict(self) -> dict[str, Any]:
        """The plane it was told, as a plane (the run's true surface is the plant's)."""
        return {**self.told.to_dict(), "estimated": True}
