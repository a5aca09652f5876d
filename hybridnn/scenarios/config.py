"""The typed configuration classes of a scenario file: one dataclass per section.

Each field is a key ([`key`][]). A section checks, when it is
made, everything that needs only the file (ranges, words, keys that go together); what
needs the arm is checked where the arm is built.
"""

from __future__ import annotations

from dataclasses import dataclass

from hybridnn._checks import positive
from hybridnn.control.guard import MAX_BAD_SAMPLES, SampleGuard
from hybridnn.control.hybrid import HybridController
from hybridnn.control.references import ExponentialApproach, Line, Sinusoid
from hybridnn.control.speed_profiles import DEFAULT_PROFILES, PROFILES
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.friction import Friction
from hybridnn.model.robot import RobotModel
from hybridnn.model.terms import TASK_DIMS, Task
from hybridnn.model.tool_axis import TOOL_AXES, TOOL_AXIS
from hybridnn.scenarios.controller_keys import ControllerSection, NetworkSection
from hybridnn.scenarios.keys import REQUIRED, constructor_kwargs, default_of, key, word_or_number
from hybridnn.scenarios.motions import MOTION_KINDS, MOTIONS
from hybridnn.scenarios.registry import PLANTS
from hybridnn.scenarios.sensor_keys import SensorSection
from hybridnn.scenarios.surface_keys import SurfaceSection
from hybridnn.simulation.faults import ControlLink, Faults
from hybridnn.simulation.limits import FORCE_BOUND
from hybridnn.simulation.loop import MODES, Mode, SafetyLimits, control_step, simulate
from hybridnn.simulation.mujoco_plant import INTEGRATORS, MujocoPlant


@dataclass(kw_only=True)
class TopSection:
    """Top-level keys."""

    duration: float = key(REQUIRED, "simulated time [s]")
    name: str = key("", "a label for the run")
    settle: float = key(1.0, "RMS and max errors in metrics.json are taken after this time [s]")

    def __post_init__(self) -> None:
        positive(self.duration, "duration")
        positive(self.settle, "settle", allow_zero=True)


@dataclass(kw_only=True)
class SimulationSection:
    """``[simulation]``: the integrator and the run's safety limits."""

    dt: float = key(default_of(simulate, "dt"), "integration step [s]")
    mode: Mode = key(
        default_of(simulate, "mode"),
        '"sampled": a digital controller, every control period, its torque held between; '
        '"continuous": the controller in every RK4 stage (the paper\'s simulations)',
        choices=MODES,
    )
    control_period: float | None = key(None, 'control period in "sampled" mode [s] (default: dt)')
    plant: str = key(
        "pinocchio",
        'the simulated arm: "pinocchio" (the built-in plant: ABA and RK4, the spring of Eq. 5) '
        'or "mujoco" (MuJoCo from the same URDF, its contact calibrated to the stiffness; '
        "the mujoco extra), or a registered plant",
        choices=PLANTS,
    )
    max_torque: float = key(
        default_of(SafetyLimits, "max_torque"),
        "a run whose torque exceeds this stops as failed [N m]",
    )
    max_weight_norm: float = key(
        default_of(SafetyLimits, "max_weight_norm"),
        "a run whose network weights exceed this stops as failed",
    )
    max_force: float | list[float] | str = key(
        "derived",
        f'a run pressing more stops as failed [N]: a number, one per plane, "derived" '
        f'({FORCE_BOUND:g} x the largest Fd of each plane) or "none"',
    )

    def __post_init__(self) -> None:
        control_step(self.dt, self.control_period, self.mode)
        self.safety_limits()
        if isinstance(self.max_force, str) and self.max_force not in ("derived", "none"):
            raise ConfigurationError(
                'a number, one per plane, "derived" or "none"', param="max_force"
            )
        values = [self.max_force] if isinstance(self.max_force, float | int) else self.max_force
        if not isinstance(values, str):
            for v in values:
                positive(v, "max_force")

    @property
    def period(self) -> float:
        """The controller's period [s] (`hybridnn.simulation.loop.control_step`)."""
        return control_step(self.dt, self.control_period, self.mode)[0]

    def safety_limits(self) -> SafetyLimits:
        """The run's safety limits from the keys (the force bound and the efforts apart)."""
        return SafetyLimits(max_torque=self.max_torque, max_weight_norm=self.max_weight_norm)


@dataclass(kw_only=True)
class RobotSection:
    """``[robot]``: the arm, its tool frame and task, the start."""

    name: str | None = key(None, "example-robot-data arm (panda, ur5, xarm7, z1, kinova, ...)")
    urdf: str | None = key(
        None,
        "URDF path, relative to the scenario file; or 'two_link_planar', "
        "'three_link_planar' for the shipped arms",
    )
    frame: str = key(REQUIRED, "end-effector frame")
    task: Task = key(default_of(RobotModel, "task"), "task rows", choices=tuple(TASK_DIMS))
    locked_joints: list[str] = key([], "joints locked at their neutral (or reference) value")
    q0: list[float] | None = key(
        None, "start configuration; found by inverse kinematics if omitted"
    )
    ik_seed: list[float] | None = key(
        None, "first guess for that inverse kinematics (default: the arm's reference posture)"
    )
    tool_axis: str = key(
        TOOL_AXIS,
        "pose task: the tool frame's axis put along the surface normal (the direction the "
        "tool pushes); the one the tool points along, away from its wrist (z1: x)",
        choices=TOOL_AXES,
    )
    tool_offset: list[float] | None = key(
        None,
        "the tool point in the frame's axes [m]: a tool the URDF lacks (a probe, a pad), its "
        "tip the task's point (e.g. [0, 0, 0.1]: 10 cm along the frame's z)",
    )
    gravity: list[float] | None = key(
        None, "gravity [m/s^2]; (0, 0, -9.81) or (0, -9.8, 0) for planar arms"
    )

    def __post_init__(self) -> None:
        if (self.name is None) == (self.urdf is None):
            raise ConfigurationError("needs exactly one of name or urdf")
        if self.tool_offset is not None and len(self.tool_offset) != 3:
            raise ConfigurationError(
                f"three numbers (x, y, z), got {len(self.tool_offset)}", param="tool_offset"
            )
        if self.gravity is not None and len(self.gravity) != 3:
            raise ConfigurationError(
                f"three numbers (x, y, z), got {len(self.gravity)}", param="gravity"
            )


@dataclass(kw_only=True)
class ForceSection:
    """``[force]``: the desired force profile."""

    desired: float | list[float] = key(
        REQUIRED, "mean desired force [N] (several planes: one per plane)", param="mean"
    )
    amplitude: float | list[float] = key(
        default_of(Sinusoid, "amplitude"),
        "Fd = desired + amplitude sin(omega t + phase) [N] (a number, or one per plane)",
    )
    omega: float | list[float] = key(
        default_of(Sinusoid, "omega"), "angular frequency of the force profile [rad/s]"
    )
    phase: float | list[float] = key(
        default_of(Sinusoid, "phase"), "phase of the force profile [rad]"
    )


@dataclass(kw_only=True)
class MotionSection:
    """``[motion]``: the desired path on the surface."""

    type: str = key("hold", "kind of desired path", choices=MOTIONS)
    start: list[float] | None = key(
        None,
        "path start on the surface [m]; default: the tool point at [robot] q0, else at "
        "ik_seed, else at the reference posture, projected on the surface",
    )
    direction: list[float] | None = key(None, "line: direction (projected on the surface)")
    speed: float | None = key(None, "line: speed [m/s]")
    length: float | None = key(
        None, "line: its length along direction [m], where it stops at rest (default: endless)"
    )
    end: list[float] | None = key(None, "line: end point (with time) [m]")
    time: float | None = key(None, "line: time to reach end [s]")
    profile: str | None = key(
        None,
        "line: how its speed runs (docs: Paths); default: "
        f"{DEFAULT_PROFILES['endless']} for an endless line, {DEFAULT_PROFILES['length']} "
        f"with a length, {DEFAULT_PROFILES['time']} for end and time",
        choices=PROFILES,
    )
    center: list[float] | None = key(None, "circle: centre [m] (default: start - radius * axis)")
    radius: float | None = key(None, "circle: radius [m]")
    period: float | None = key(None, "circle: time of one turn [s]")
    axis: list[float] | None = key(
        None,
        "circle: in-plane direction from centre to start (default: "
        "world x projected on the surface)",
    )
    target: list[float] | None = key(None, "exponential: point approached [m]")
    rate: float = key(
        default_of(ExponentialApproach, "rate"), "exponential: inverse time constant [1/s]"
    )
    coords: list[float] | None = key(
        None,
        "surface: the start in the surface's coordinates (sphere: latitude, longitude "
        "[rad]; cylinder: angle [rad], height [m]; heightmap: x, y [m])",
    )
    coord_rates: list[float] | None = key(None, "surface: the coordinates' rates [per s]")
    ramp: float = key(
        default_of(Line, "ramp"),
        "line, circle, surface: time constant of the smooth start [s] (a trapezoid's: the "
        "duration of each ramp)",
    )

    def __post_init__(self) -> None:
        needs = MOTION_KINDS[self.type].needs
        given = [all(getattr(self, k) is not None for k in group) for group in needs]
        if needs and not any(given):
            options = ", or ".join(" and ".join(group) for group in needs)
            article = "an" if self.type[0] in "aeiou" else "a"
            raise ConfigurationError(f"{article} {self.type} needs {options}")
        if self.type == "line" and all(given):
            raise ConfigurationError("a line needs direction and speed, or end and time")
        if self.length is not None and self.end is not None:
            raise ConfigurationError(
                "a line to an end point has its length (end - start): give length with "
                "direction and speed",
                param="length",
            )
        positive(self.rate, "rate")
        positive(self.ramp, "ramp", allow_zero=True)


#: The [faults] keys that are not the plant's (the control link's, the guard's), and the link's
#: constructor parameters.
_NOT_PLANT = ("miss_rate", "miss_burst", "command_delay", "max_missed", "max_bad_samples")
_LINK_PARAMS = ("miss_rate", "burst", "delay", "max_missed")


@dataclass(kw_only=True)
class FaultsSection:
    """``[faults]``: what the plant and the sensor do wrong ([`Faults`][])."""

    start_offset: float = key(0.0, "start this far off the surface (free-space approach) [m]")
    force_noise: float = key(
        default_of(Faults, "force_noise"), "std of white noise on the measured force [N]"
    )
    force_bias: float = key(
        default_of(Faults, "force_bias"), "constant offset of the measured force [N]"
    )
    seed: int = key(default_of(Faults, "seed"), "seed of the sensor noise")
    step_time: float | None = key(None, "the surface steps away at this time [s]")
    step_duration: float = key(default_of(Faults, "step_duration"), "... for this long [s]")
    step_distance: float = key(
        default_of(Faults, "step_distance"), "... by this distance along its normal [m]"
    )
    surface_half_size: float | None = key(
        None, "half side of a square surface around its point [m]; no contact off its edge"
    )
    payload_mass: float = key(
        default_of(Faults, "payload_mass"), "point mass added at the tool [kg]"
    )
    payload_time: float = key(default_of(Faults, "payload_time"), "... at this time [s]")
    wrench_sensor: bool = key(
        default_of(Faults, "wrench_sensor"),
        "a 6-axis force/torque sensor at the tool: the measurement carries the contact wrench",
    )
    sensor_delay: int = key(
        default_of(Faults, "sensor_delay"), "the measurement is this many control steps old"
    )
    sensor_range: float | None = key(
        None,
        "the force sensor saturates at this value per axis [N]; the controller rejects a "
        "reading at it (and a NaN), holding the last good one",
    )
    bad_sample_rate: float = key(
        default_of(Faults, "bad_sample_rate"),
        "probability that a sample comes as NaN (a dropped packet)",
    )
    max_bad_samples: int = key(
        MAX_BAD_SAMPLES, "bad samples in a row after which the controller stops the run"
    )
    miss_rate: float = key(
        default_of(ControlLink, "miss_rate"),
        'probability that a control cycle starts a burst of missed cycles ("sampled" mode): '
        "the arm keeps the last torque it received",
    )
    miss_burst: int = key(
        default_of(ControlLink, "burst"), "control cycles in such a burst", param="burst"
    )
    command_delay: int = key(
        default_of(ControlLink, "delay"),
        "control periods between a command and the arm (a transport delay)",
        param="delay",
    )
    max_missed: int = key(
        default_of(ControlLink, "max_missed"),
        "missed cycles in a row that stop the run, as they stop a real arm (libfranka's 20)",
    )

    def __post_init__(self) -> None:
        positive(self.start_offset, "start_offset", allow_zero=True)
        self.faults()
        self.link()
        self.guard()

    def faults(self) -> Faults:
        """The plant's and the sensor's faults (the keys of the plant and the sensor)."""
        return Faults(**constructor_kwargs(self, exclude=("start_offset", *_NOT_PLANT)))

    def guard(self) -> SampleGuard:
        """The controller's guard against bad samples, for this sensor's range."""
        return SampleGuard(self.sensor_range, self.max_bad_samples)

    def link(self) -> ControlLink:
        """The control link's faults (missed and late cycles), seeded as the sensor."""
        kw = constructor_kwargs(self)
        return ControlLink(seed=self.seed, **{k: kw[k] for k in _LINK_PARAMS})


@dataclass(kw_only=True)
class JointsSection:
    """``[joints]``: friction and rotor inertia of the joints, in the plant (and the model)."""

    damping: float | list[float] | str = key(
        "none",
        'viscous friction [N m s/rad]: a number, one per joint, "urdf" (the URDF\'s '
        '<dynamics damping>) or "none"',
    )
    friction: float | list[float] | str = key(
        "none",
        'Coulomb friction [N m]: a number, one per joint, "urdf" (<dynamics friction>) or "none"',
    )
    slip_speed: float = key(
        default_of(Friction, "joint_slip_speed"),
        "built-in plant: regularisation speed of the Coulomb friction [rad/s]",
        param="joint_slip_speed",
    )
    armature: float | list[float] | None = key(None, "rotor inertia per joint [kg m^2]")
    in_model: bool = key(
        False,
        "the controller's model (known or nominal) has the same joint friction and armature",
    )

    def __post_init__(self) -> None:
        for name in ("damping", "friction"):
            word_or_number(getattr(self, name), name, ("urdf", "none"))
        positive(self.slip_speed, "joint_slip_speed")


@dataclass(kw_only=True)
class MujocoSection:
    """``[mujoco]``: the MuJoCo plant (``[simulation] plant = "mujoco"``)."""

    integrator: str = key(
        default_of(MujocoPlant, "integrator"),
        "MuJoCo's integrator (its own default is the semi-implicit Euler)",
        choices=INTEGRATORS,
    )
    impedance: float = key(
        default_of(MujocoPlant, "impedance"),
        "the contact's constant impedance d (small: a spring whose force is K x penetration)",
    )
    impratio: float = key(
        default_of(MujocoPlant, "impratio"),
        "friction-to-normal impedance ratio (large: little creep while sticking)",
    )


@dataclass(kw_only=True)
class NullspaceSection:
    """``[nullspace]``: the redundant joints' posture objective."""

    gain: float = key(
        default_of(HybridController, "posture_gain"),
        "posture gain k of qd' = -k (q - q_rest) [1/s]",
        param="posture_gain",
    )
    rest: list[float] | None = key(
        None, "rest posture (default: the start configuration)", param="rest_posture"
    )


#: Section name (``""`` for the top level) -> its configuration class, in file order.
SECTIONS: dict[str, type] = {
    "": TopSection,
    "simulation": SimulationSection,
    "robot": RobotSection,
    "surface": SurfaceSection,
    "force": ForceSection,
    "motion": MotionSection,
    "controller": ControllerSection,
    "network": NetworkSection,
    "faults": FaultsSection,
    "sensor": SensorSection,
    "nullspace": NullspaceSection,
    "joints": JointsSection,
    "mujoco": MujocoSection,
}
