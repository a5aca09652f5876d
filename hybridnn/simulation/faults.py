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
        sensor_range: The sensor saturates at this value per axis [N] (None: never).
        bad_sample_rate: Probability that a sample comes as NaN (a dropped packet).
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
    sensor_range: float | None = None
    bad_sample_rate: float = 0.0

    def __post_init__(self) -> None:
        if self.sensor_range is not None:
            positive(self.sensor_range, "sensor_range")
        if not 0.0 <= self.bad_sample_rate < 1.0:
            raise ConfigurationError(
                f"bad_sample_rate must be in [0, 1), got {self.bad_sample_rate!r}",
                param="bad_sample_rate",
            )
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

    def sensor(self, normal: np.ndarray | None) -> ForceSensor:
        """A fresh sensor with this noise, bias and delay, for a contact's normal(s) ``(p, 3)``.

        None: normals that move with the tool (a curved surface).
        """
        return ForceSensor(
            self.force_noise,
            self.force_bias,
            self.seed,
            normal=normal,
            wrench=self.wrench_sensor,
            delay=int(self.sensor_delay),
            limit=self.sensor_range,
            bad_rate=self.bad_sample_rate,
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
        limit: float | None = None,
        bad_rate: float = 0.0,
    ) -> None:
        """Store the noise [N], bias [N], delay [steps], range [N], NaN rate; seed the noise."""
        self.limit, self.bad_rate = limit, bad_rate
        self.noise, self.bias = noise, bias
        self.rng = np.random.default_rng(seed)
        # The contact's normals (p, 3): a wrench's force splits into their directions.
        # None: they move (a curved surface): the measured force is the contact's own.
        self.normals = None if normal is None else np.atleast_2d(normal)
        self._split = None if normal is None else np.linalg.pinv(np.atleast_2d(normal).T)
        self.wrench = wrench
        self.delay = delay
        self._queue: deque[tuple[np.ndarray, np.ndarray | None]] = deque()

    def __call__(
        self, force: np.ndarray, wrench: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The measurement now: ``(normal force (p,), wrench (6,) or None)``."""
        if self.wrench and self.normals is not None and self._split is not None:
            true = np.zeros(6) if wrench is None else wrench
            w = true.copy()
            w[:3] += self.bias * self.normals.sum(axis=0)
            if self.noise:
                w[:3] += self.noise * self.rng.standard_normal(3)
            sample: tuple[np.ndarray, np.ndarray | None] = (
                self._split @ w[:3],
                w,
            )
        elif self.wrench:  # moving normals: the force measured along the contact's own
            w = (np.zeros(6) if wrench is None else wrench).copy()
            noise = self.noise * self.rng.standard_normal(3) if self.noise else np.zeros(3)
            w[:3] += noise
            along = w[:3] / max(float(np.linalg.norm(w[:3])), 1e-12)
            w[:3] += self.bias * along
            sample = (force + self.bias + float(noise @ along), w)
        else:
            measured = force + self.bias
            if self.noise:
                measured = measured + self.noise * self.rng.standard_normal(force.shape)
            sample = (measured, None)
        sample = self._degrade(sample)
        if not self.delay:
            return sample
        self._queue.append(sample)
        while len(self._queue) > self.delay + 1:
            self._queue.popleft()
        return self._queue[0]

    def _degrade(
        self, sample: tuple[np.ndarray, np.ndarray | None]
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The sample as the sensor gives it: clipped at its range, now and then a NaN."""
        force, wrench = sample
        if self.limit is not None:
            force = np.clip(force, -self.limit, self.limit)
            wrench = None if wrench is None else np.clip(wrench, -self.limit, self.limit)
        if self.bad_rate and self.rng.random() < self.bad_rate:
            force = np.full_like(force, np.nan)
            wrench = None if wrench is None else np.full_like(wrench, np.nan)
        return force, wrench


NO_FAULTS = Faults()


#: A real torque interface stops the arm after this many control cycles missed in a row
#: (libfranka's).
MAX_MISSED_CYCLES = 20


@dataclass(frozen=True)
class ControlLink:
    """The link between the controller and a torque-controlled arm, as a real one behaves.

    A cycle whose command is late is dropped: the arm keeps the last torque it received.
    Misses come in bursts: each cycle not already missed starts a burst of ``burst``
    cycles with probability ``miss_rate``; ``delay`` whole periods pass between a command
    and the arm (a transport delay). ``max_missed`` misses in a row stop the run, as they
    stop the arm.

    Attributes:
        miss_rate: Probability that a cycle starts a burst of misses.
        burst: Cycles in a burst.
        delay: Control periods between a command and the arm.
        max_missed: Misses in a row that stop the run.
        seed: Seed of the misses.
    """

    miss_rate: float = 0.0
    burst: int = 1
    delay: int = 0
    max_missed: int = MAX_MISSED_CYCLES
    seed: int = 0

    def __post_init__(self) -> None:
        if not 0.0 <= self.miss_rate < 1.0:
            raise ConfigurationError(
                f"miss_rate must be in [0, 1), got {self.miss_rate!r}", param="miss_rate"
            )
        for name, low in (("burst", 1), ("delay", 0), ("max_missed", 1)):
            value = getattr(self, name)
            if int(value) != value or value < low:
                raise ConfigurationError(
                    f"{name} must be a whole number >= {low}, got {value!r}", param=name
                )

    @property
    def active(self) -> bool:
        """Whether it does anything (a miss rate or a delay)."""
        return self.miss_rate > 0.0 or self.delay > 0

    def schedule(self, steps: int) -> np.ndarray:
        """Which of ``steps`` cycles are missed (the first never is), drawn from ``seed``."""
        rng = np.random.default_rng(self.seed)
        missed = np.zeros(steps, dtype=bool)
        k = 1
        while k < steps:
            if rng.random() < self.miss_rate:
                missed[k : k + int(self.burst)] = True
                k += int(self.burst)
            else:
                k += 1
        return missed

    def stop_at(self, missed: np.ndarray) -> int | None:
        """The cycle at which ``max_missed`` misses in a row stop the arm (None: never)."""
        run = 0
        for k, m in enumerate(missed):
            run = run + 1 if m else 0
            if run >= self.max_missed:
                return k
        return None


class LinkRun:
    """A [`ControlLink`][] over one run: which cycles are missed, what the arm applies."""

    def __init__(self, link: ControlLink, steps: int) -> None:
        """The run's misses drawn, nothing sent yet."""
        self.missed = link.schedule(steps)
        self.stop = link.stop_at(self.missed)
        self.max_missed = int(link.max_missed)
        self.delay = int(link.delay)
        self._queue: deque[np.ndarray] = deque()
        self.applied: np.ndarray | None = None

    def send(self, k: int, tau: np.ndarray) -> np.ndarray:
        """The torque the arm applies in cycle ``k`` when the controller sends ``tau``.

        A missed cycle's command is dropped (the arm keeps the last torque it applied);
        the others arrive ``delay`` cycles late (the first command until then).
        """
        if self.missed[k] and self.applied is not None:
            return self.applied
        self._queue.append(tau)
        if len(self._queue) > self.delay:
            self.applied = self._queue.popleft()
        elif self.applied is None:
            self.applied = self._queue[0]
        return self.applied
