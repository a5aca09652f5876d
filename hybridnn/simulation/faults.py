"""Faults of the world a controller must survive: they act on the plant and the sensor.

The controller never sees these settings; the simulation applies them:

- contact loss: the surface steps away along its normal by ``step_distance`` for
  ``step_duration`` seconds from ``step_time``, and a finite surface
  (``surface_half_size``) whose edge the path may leave;
- force sensor: white noise of standard deviation ``force_noise`` and a constant
  ``force_bias`` on the measured force, drawn once per control step from ``seed``;
- a payload of ``payload_mass`` kilograms fixed to the tool from ``payload_time`` on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybridnn._checks import positive


@dataclass(frozen=True)
class Faults:
    """Plant and sensor faults (all off by default).

    Attributes:
        force_noise: Standard deviation of the force sensor's white noise [N].
        force_bias: Constant offset of the force sensor [N].
        seed: Seed of the noise.
        step_time: Time the surface steps away [s] (None: never).
        step_duration: How long it stays away [s].
        step_distance: How far it steps back along its normal [m].
        surface_half_size: Half the side of a square surface around its point [m]
            (None: an infinite plane); off it, there is no contact.
        payload_mass: Point mass added at the tool [kg].
        payload_time: Time the payload is added [s].
    """

    force_noise: float = 0.0
    force_bias: float = 0.0
    seed: int = 0
    step_time: float | None = None
    step_duration: float = 0.0
    step_distance: float = 0.0
    surface_half_size: float | None = None
    payload_mass: float = 0.0
    payload_time: float = 0.0

    def __post_init__(self) -> None:
        positive(self.force_noise, "force_noise", allow_zero=True)
        positive(self.step_duration, "step_duration", allow_zero=True)
        positive(self.step_distance, "step_distance", allow_zero=True)
        positive(self.payload_mass, "payload_mass", allow_zero=True)
        if self.surface_half_size is not None:
            positive(self.surface_half_size, "surface_half_size")

    def surface_offset(self, t: float) -> float:
        """How far the surface has stepped back along its normal at time ``t`` [m]."""
        if self.step_time is None:
            return 0.0
        return (
            self.step_distance if self.step_time <= t < self.step_time + self.step_duration else 0.0
        )

    def sensor(self) -> ForceSensor:
        """A fresh force sensor with this noise and bias."""
        return ForceSensor(self.force_noise, self.force_bias, self.seed)


class ForceSensor:
    """Measured force = true force + bias + white noise (one draw per control step)."""

    def __init__(self, noise: float, bias: float, seed: int) -> None:
        """Store the noise [N], the bias [N] and seed the noise."""
        self.noise, self.bias = noise, bias
        self.rng = np.random.default_rng(seed)

    def __call__(self, force: np.ndarray) -> np.ndarray:
        """The measured force ``(p,)`` [N] for the true one ``(p,)``."""
        if self.noise == 0.0:
            return force + self.bias
        return force + self.bias + self.noise * self.rng.standard_normal(force.shape)


NO_FAULTS = Faults()
