"""Beyond the paper: the surface stiffness estimated online (Assumption 2 relaxed).

The paper assumes the stiffness ``K`` known; the controller uses it in ``K+`` (Eq. 9) and
in the force rate ``F' = K J q'``. With a wrong ``K`` the force loop's gain is off by the
ratio: a controller that believes the surface 3-10 times softer than it is presses 1.5 Fd
from rest on a soft one. [`StiffnessEstimator`][] estimates ``K`` from the measured force
and the tool's depth ``d`` below the plane the controller is told (from the kinematics):
in contact ``F = K d`` (Eq. 5), so an exponentially weighted least-squares fit through the
origin, ``K = sum(F d) / sum(d^2)`` with forgetting time ``tau``, follows it. It fits
levels, not differences: a force sensor's noise in ``F`` averages out, where a fit of
``dF = K dd`` over each period is biased by it (the loop moves the tool in answer to the
noise of the sample before; with 1 N of noise that fit ran to its bounds). It needs the
plane's position (the touch cap uses it too; a plane told a distance ``e`` off biases the
estimate by ``e / d``), and keeps its estimate out of contact and until ``sum(d^2)``
reaches ``min_excitation``.

[`StiffnessAdaptiveController`][] is the hybrid controller with that estimate fed into
its ``K`` before every step (sampled mode only: the estimate is a discrete-time state).
It is a scenario's default in sampled mode against one plane (``[controller]
stiffness_estimate = "auto"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from hybridnn._checks import positive
from hybridnn.control.hybrid import HybridController, HybridOutput
from hybridnn.control.interface import ControlOutput, Measurement
from hybridnn.exceptions import ConfigurationError


class StiffnessEstimator:
    """Exponentially weighted least squares of ``F = K d``, one sample per period.

    Args:
        k0: The prior estimate [N/m] (the stiffness the controller was given).
        period: Control period [s].
        tau: Forgetting time [s].
        min_excitation: Smallest ``sum(d^2)`` [m^2] that updates the estimate (1e-8: one
            sample 0.1 mm deep).
        bounds: The estimate is kept within ``k0 * bounds``.
    """

    def __init__(
        self,
        k0: float,
        period: float,
        tau: float = 0.5,
        min_excitation: float = 1e-8,
        bounds: tuple[float, float] = (0.1, 10.0),
    ) -> None:
        self.k0 = positive(k0, "stiffness")
        self.forget = math.exp(-positive(period, "period") / positive(tau, "tau"))
        self.min_excitation = min_excitation
        self.bounds = (bounds[0] * k0, bounds[1] * k0)
        self.reset()

    def reset(self) -> None:
        """Back to the prior."""
        self.k = self.k0
        self._sdd = self._sdf = 0.0

    def update(self, force: float, depth: float) -> float:
        """The estimate after a sample of the force [N] and the depth below the plane [m].

        Only a sample in contact (both positive) is fitted.
        """
        if force > 0.0 and depth > 0.0:
            self._sdd = self.forget * self._sdd + depth * depth
            self._sdf = self.forget * self._sdf + depth * force
            if self._sdd > self.min_excitation:
                self.k = min(max(self._sdf / self._sdd, self.bounds[0]), self.bounds[1])
        return self.k


class StiffnessAdaptiveController(HybridController):
    """The hybrid controller with the surface stiffness estimated online.

    Takes [`HybridController`][]'s arguments, plus ``stiffness_tau`` (the estimator's
    forgetting time [s]).
    """

    def __init__(self, *args: Any, stiffness_tau: float = 0.5, **kwargs: Any) -> None:
        """Set up the controller and the estimator (prior: the surface's stiffness)."""
        super().__init__(*args, **kwargs)
        if self.p != 1:
            raise ConfigurationError(
                "the stiffness estimate is for one force direction", param="stiffness_estimate"
            )
        self.sampled_only = True
        self.estimator = StiffnessEstimator(self.surface.stiffness, self.period, stiffness_tau)
        self._K0, self._K_plus0 = self.K.copy(), self.K_plus.copy()

    def reset_state(self) -> None:
        """The network, the filter, the start, and the estimate back to the prior."""
        super().reset_state()
        self.estimator.reset()
        self.K, self.K_plus = self._K0.copy(), self._K_plus0.copy()
        self.gains = self.reference_gains()

    def step(self, measurement: Measurement) -> ControlOutput:
        """Update the stiffness from this sample, then the hybrid controller's step."""
        if self.guard.is_bad(measurement):  # a bad sample teaches the estimate nothing
            return super().step(measurement)
        depth = self.surface.planes[0].penetration(self.robot.kinematics(measurement.q)[0])
        k = self.estimator.update(float(measurement.force[0]), depth)
        ratio = k / self.estimator.k0
        self.K = ratio * self._K0
        self.K_plus = self._K_plus0 / ratio  # K+ = K^T (K K^T)^-1 scales as 1 / k
        self.gains = self.gains._replace(K=self.K, K_plus=self.K_plus)
        return super().step(measurement)

    def evaluate(self, measurement: Measurement) -> StiffnessOutput:
        """The hybrid controller's output, with the current estimate among its diagnostics."""
        out = super().evaluate(measurement)
        values = {f.name: getattr(out, f.name) for f in fields(out)}
        return StiffnessOutput(**values, stiffness=self.estimator.k)


@dataclass(slots=True, kw_only=True)
class StiffnessOutput(HybridOutput):
    """[`HybridOutput`][] and the stiffness estimate [N/m]."""

    stiffness: float = 0.0

    def diagnostics(self) -> dict[str, float | np.ndarray]:
        """The hybrid controller's, and ``stiffness``."""
        return {**HybridOutput.diagnostics(self), "stiffness": self.stiffness}
