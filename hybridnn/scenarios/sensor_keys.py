"""``[sensor]``: a wrist force/torque sensor with a tool below it, and how a run gets one.

With ``type = "wrist"`` the plant's arm carries the tool (its mass and inertia, in the
built-in plant's model, MuJoCo's and the controller's: the user declared it), the sensor
reads what a real one does
([`hybridnn.simulation.wrist_sensor`][hybridnn.simulation.wrist_sensor]) and the
controller gets the contact from it through
[`WristCompensation`][hybridnn.control.wrist.WristCompensation]. The bad samples and their
seed are ``[faults] bad_sample_rate`` and ``seed``; ``[faults] max_bad_samples`` stops the
run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hybridnn.control.wrist import WristCompensation
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import Surface
from hybridnn.model.wrist import Tool, WristMount
from hybridnn.scenarios.keys import default_of, key
from hybridnn.simulation.wrist_sensor import WristChannel, WristSignal

#: The sensors a scenario may name: the [faults] sensor (the contact force, noise, bias) or
#: a wrist force/torque sensor.
SENSOR_TYPES = ("none", "wrist")


@dataclass(kw_only=True)
class SensorSection:
    """``[sensor]``: where the force is measured (a wrist sensor, a tool below it)."""

    type: str = key(
        "none",
        '"none": the [faults] sensor (the contact force with its noise and bias); "wrist": a '
        "6-axis sensor at a frame with a tool below it (built-in or MuJoCo plant, sampled mode)",
        choices=SENSOR_TYPES,
    )
    frame: str | None = key(None, "the frame the sensor is fixed to (default: the tool frame)")
    xyz: list[float] = key([0.0, 0.0, 0.0], "its origin in that frame [m]")
    rpy: list[float] = key([0.0, 0.0, 0.0], "its orientation from that frame [rad]")
    tool_mass: float = key(
        default_of(Tool, "mass"), "the tool below it [kg] (in the plant and the controller's model)"
    )
    tool_com: list[float] = key([0.0, 0.0, 0.0], "the tool's centre of mass, sensor frame [m]")
    tool_inertia: list[float] = key(
        [0.0, 0.0, 0.0], "its principal moments about the centre of mass [kg m^2]"
    )
    offset: float | list[float] = key(
        default_of(WristSignal, "offset"), "the sensor's offset, a number or 6 [N, N m]"
    )
    drift: float | list[float] = key(
        default_of(WristSignal, "drift"), "the offset's rate, a number or 6 [N/s, N m/s]"
    )
    noise: float | list[float] = key(
        default_of(WristSignal, "noise"), "std of its white noise, a number or 6 [N, N m]"
    )
    bandwidth: float | None = key(None, "cut-off of its first-order low-pass [Hz]")
    limit: float | list[float] | None = key(
        None,
        "its range per axis [N, N m]: a reading saturates there and is rejected",
        name="range",
    )
    zero: bool = key(True, "zero the offset at the start posture, at rest and off the surface")
    zero_samples: int = key(
        default_of(WristSignal, "zero_samples"), "readings averaged to zero the sensor"
    )
    compensate: bool = key(
        True, "remove the tool's own wrench (weight, inertia) before the law uses the reading"
    )
    inertial: bool = key(
        True, "with compensate, its inertial wrench too (acceleration from the velocity)"
    )

    def __post_init__(self) -> None:
        self.tool()
        self.signal(0.0, 0)

    @property
    def wrist(self) -> bool:
        """Whether a wrist sensor is declared."""
        return self.type == "wrist"

    def tool(self) -> Tool:
        """The tool below the sensor."""
        com, inertia = (tuple(float(x) for x in v) for v in (self.tool_com, self.tool_inertia))
        return Tool(self.tool_mass, com, inertia)

    def mount(self, robot: RobotModel) -> WristMount:
        """The sensor on ``robot``, the tool below it."""
        return WristMount(robot, self.frame, self.xyz, self.rpy, self.tool())

    def with_tool(self, robot: RobotModel) -> RobotModel:
        """``robot`` carrying the declared tool as a body (``robot`` itself without one).

        The arm the plant simulates, the controller's model and its nominal model all carry
        it (the nominal's masses are scaled, the tool's are as declared): the torque that
        holds the arm, and the network's start less the nominal's gravity, include its load.
        """
        if not self.wrist or self.tool_mass <= 0.0:
            return robot
        return robot.copy(payload=self.mount(robot).payload())

    def signal(self, bad_rate: float, seed: int) -> WristSignal:
        """Its electronics, with the [faults] bad-sample rate and seed."""
        return WristSignal(
            self.offset,
            self.drift,
            self.noise,
            self.bandwidth,
            self.limit,
            bad_rate,
            seed,
            self.zero_samples,
        )

    def channel(
        self,
        robot: RobotModel,
        normals: Surface | np.ndarray,
        period: float,
        bad_rate: float,
        seed: int,
    ) -> Callable[[], WristChannel]:
        """What makes a fresh sensor channel for each run of the plant.

        Args:
            robot: The arm (with the tool as a body, as the plant has it).
            normals: The contact's surface (its normals at the tool at each reading: a
                curved surface's local one) or fixed normals ``(p, 3)``.
            period: The control period [s].
            bad_rate: ``[faults] bad_sample_rate``.
            seed: ``[faults] seed``.
        """
        signal = self.signal(bad_rate, seed)

        def fresh() -> WristChannel:
            compensation = WristCompensation(
                self.mount(robot),
                normals,
                period,
                compensate=self.compensate,
                inertial=self.inertial,
                limit=self.limit,
            )
            return WristChannel(self.mount(robot), signal, compensation, period, zero=self.zero)

        return fresh
