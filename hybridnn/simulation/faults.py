"""Faults of the world a controller must survive: they act on the plant and the sensor.

The controller never sees these settings; the simulation applies them:

- contact loss: the surface steps away along its normal by ``step_distance`` for
  ``step_duration`` seconds from ``step_time``, and a finite surface
  (``surface_half_size``) whose edge the path may leave;
- force sensor: white noise of standard deviation ``force_noise`` and a constant
  ``force_bias`` on the measured force, drawn once per control step from ``seed``, and a
  delay of ``sensor_delay`` control steps; a 6-axis sensor (``wrench_sensor``) measures
  the whole contact force, noise on each axis, the bias along the normal;
- a payload of ``payload_mass`` kilograms fixed to the tool from ``payload_time`` on.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from hybridnn._checks import positive
from hybridnn.exceptions import ConfigurationError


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
        wrench_sensor: A 6-axis force/torque sensor at the tool (the measurement carries
            the contact wrench: normal and friction force).
        sensor_delay: The measurement is this many control steps old.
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
    wrench_sensor: bool = False
    sensor_delay: int = 0

    def __post_init__(self) -> None:
        positive(self.force_noise, "force_noise", allow_zero=True)
        positive(self.step_duration, "step_duration", allow_zero=True)
        positive(self.step_distance, "step_distance", allow_zero=True)
        positive(self.payload_mass, "payload_mass", allow_zero=True)
        if self.surface_half_size is not None:
            positive(self.surface_half_size, "surface_half_size")
        if int(self.sensor_delay) != self.sensor_delay or self.sensor_delay < 0:
            raise ConfigurationError(
                f"sensor_delay must be a whole number of control steps >= 0, got "
                f"{self.sensor_delay!r}",
                param="sensor_delay",
            )

    def surface_offset(self, t: float) -> float:
        """How far the surface has stepped back along its normal at time ``t`` [m]."""
        if self.step_time is None:
            return 0.0
        return (
            self.step_distance if self.step_time <= t < self.step_time + self.step_duration else 0.0
        )

    def sensor(self, normal: np.ndarray) -> ForceSensor:
        """A fresh sensor with this noise, bias and delay, for a contact's normal(s) ``(p, 3)``."""
        return ForceSensor(
            self.force_noise,
            self.force_bias,
            self.seed,
            normal=normal,
            wrench=self.wrench_sensor,
            delay=int(self.sensor_delay),
        )


class ForceSensor:
    """Measured = true + bias (along the normal) + white noise, ``delay`` control steps old.

    Called once per control step with the true normal force ``(p,)`` and the true wrench
    ``(6,)`` (the wrench the tool exerts on the environment, force first); returns the
    measured normal force and, for a 6-axis sensor, the measured wrench (else None). With
    a wrench, the measured normal forces are its force split along the contact's normals
    (``normal . wrench[:3]`` for one plane); the bias is along each normal.
    """

    def __init__(
        self,
        noise: float,
        bias: float,
        seed: int,
        *,
        normal: np.ndarray | None = None,
        wrench: bool = False,
        delay: int = 0,
    ) -> None:
        """Store the noise [N], the bias [N], the delay [steps] and seed the noise."""
        self.noise, self.bias = noise, bias
        self.rng = np.random.default_rng(seed)
        # The contact's normals (p, 3): a wrench's force splits into their directions.
        self.normals = np.atleast_2d(np.array([1.0, 0.0, 0.0]) if normal is None else normal)
        self._split = np.linalg.pinv(self.normals.T)  # F = pinv(N^T) f
        self.wrench = wrench
        self.delay = delay
        self._queue: deque[tuple[np.ndarray, np.ndarray | None]] = deque()

    def __call__(
        self, force: np.ndarray, wrench: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The measurement now: ``(normal force (p,), wrench (6,) or None)``."""
        if self.wrench:
            true = np.zeros(6) if wrench is None else wrench
            w = true.copy()
            w[:3] += self.bias * self.normals.sum(axis=0)
            if self.noise:
                w[:3] += self.noise * self.rng.standard_normal(3)
            sample: tuple[np.ndarray, np.ndarray | None] = (
                self._split @ w[:3],
                w,
            )
        else:
            measured = force + self.bias
            if self.noise:
                measured = measured + self.noise * self.rng.standard_normal(force.shape)
            sample = (measured, None)
        if not self.delay:
            return sample
        self._queue.append(sample)
        while len(self._queue) > self.delay + 1:
            self._queue.popleft()
        return self._queue[0]


NO_FAULTS = Faults()
