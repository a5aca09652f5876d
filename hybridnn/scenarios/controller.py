"""The controller of a scenario, its gains, network and limits, and the stability check.

Keys left out take the defaults of [`hybridnn.control.tuning`][hybridnn.control.tuning], derived
from the arm's inertia at the start ``M(q0)``, the control period, the desired force and the URDF's
effort limits; [`check_scenario_stability`][] refuses the gains and steps that cannot be stable.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from hybridnn._checks import gain_matrix, vector
from hybridnn.control.decomposition import Damping
from hybridnn.control.hybrid import USES_NETWORK, USES_NOMINAL, HybridController
from hybridnn.control.network import HIDDEN_UNITS, Network
from hybridnn.control.normal_estimate import EstimatedNormal
from hybridnn.control.references import ForceProfiles, Profile, Sinusoid
from hybridnn.control.stiffness import StiffnessAdaptiveController
from hybridnn.control.tuning import Defaults, Loop, arm_defaults, check_stability
from hybridnn.exceptions import ConfigurationError, RunFileError, ScenarioError
from hybridnn.model.arms import perturbed, robots_dir
from hybridnn.model.curved import CurvedSurface
from hybridnn.model.friction import NO_FRICTION, Friction
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import Planes, PlaneSurface, Surface
from hybridnn.scenarios.config import ControllerSection
from hybridnn.scenarios.plants import urdf_or_value
from hybridnn.scenarios.scenario import Scenario, blame, section_kwargs
from hybridnn.simulation.run_folder import read_learned

#: Nominal models shipped with the library (``[controller] nominal_urdf``).
SHIPPED_NOMINAL = {"two_link_planar_incorrect"}


def scenario_nominal(scenario: Scenario, robot: RobotModel) -> RobotModel:
    """The nominal model of a scenario: another URDF, or the arm with scaled masses."""
    c = scenario.controller
    path = c.nominal_urdf
    if path is not None:
        file = (
            robots_dir() / f"{path}.urdf" if path in SHIPPED_NOMINAL else scenario.base_dir / path
        )
        if not file.is_file():
            raise ScenarioError(
                f"{scenario.where('controller', 'nominal_urdf')} = {path!r}: no such file {file}"
            )
        base = robot.with_urdf(file.read_text())
        return scenario.sensor.with_tool(perturbed(base, c.mass_scale, c.link_scales or None))
    # A URDF's text has no wrist sensor's tool: it is put back, as declared.
    return scenario.sensor.with_tool(perturbed(robot, c.mass_scale, c.link_scales or None))


def _check_links(robot: RobotModel, link_scales: dict[str, float]) -> None:
    """Every link ``link_scales`` names is a link of the arm (whatever the compensator)."""
    if not link_scales:
        return
    links = {f.name for f in robot.full_model.frames if f.type == pin.FrameType.BODY}
    unknown = sorted(set(link_scales) - links)
    if unknown:
        raise ConfigurationError(
            f"no link {', '.join(map(repr, unknown))} in the arm; "
            f"links: {', '.join(sorted(links))}",
            param="link_scales",
        )


def build_controller(
    scenario: Scenario,
    robot: RobotModel,
    surface: Surface,
    force: Sinusoid | ForceProfiles,
    motion: Profile,
    q0: np.ndarray,
    orientation: Any,
    effort: np.ndarray | None,
    friction: Friction = NO_FRICTION,
    armature: np.ndarray | None = None,
) -> HybridController:
    """The scenario's controller, with the derived defaults for the keys left out.

    With ``[joints] in_model``, its model (known or nominal) has the plant's joint
    friction (``friction``'s joint part) and rotor inertias (``armature``).

    Raises:
        ScenarioError: naming the key of a value that a constructor refuses.
    """
    c, sim = scenario.controller, scenario.simulation
    in_model = scenario.joints.in_model
    model = robot.copy(armature if in_model else None)  # the controller's model of the arm
    posture = q0 if scenario.nullspace.rest is None else scenario.nullspace.rest
    with blame(scenario, "controller", "nullspace"):
        _check_links(robot, c.link_scales)
        nominal = _nominal(scenario, model, armature if in_model else None)
        d = arm_defaults(
            model,
            vector(posture, robot.nq, "rest_posture"),
            sim.period,
            p=surface.p,
            force_max=force.maximum,
            nominal=nominal if c.compensator == "nominal-nn" else None,
            kd=_kd(c, model, posture),
            hidden=scenario.network.hidden,
        )
        torque_limit = urdf_or_value(c.torque_limit, effort, "torque_limit")
        rate_limit = urdf_or_value(c.torque_rate_limit, d.torque_rate_limit, "torque_rate_limit")
        if sim.mode != "sampled":
            rate_limit = None  # the default envelope: a continuous run has no period to limit
    network = _network(scenario, model, surface, d) if c.compensator in USES_NETWORK else None
    estimate = estimates_stiffness(c, sim.mode, surface)
    cls = StiffnessAdaptiveController if estimate else HybridController
    extra: dict[str, Any] = {"stiffness_tau": c.stiffness_tau} if estimate else {}
    with blame(scenario, "controller", "nullspace", "simulation"):
        return cls(
            model,
            _controller_surface(surface, c.stiffness_scale, c.normal_estimate),
            force,
            motion,
            compensator=c.compensator,
            nominal=nominal,
            network=network,
            lam=c.lam,
            kd=d.kd,
            period=sim.period,
            orientation=orientation,
            posture_gain=scenario.nullspace.gain,
            rest_posture=posture,
            damping=Damping(threshold=c.damping_threshold, max_damping=c.max_damping),
            torque_limit=torque_limit,
            torque_rate_limit=rate_limit,
            force_filter=c.force_filter,
            soft_start=c.soft_start,
            wrench_feedforward=c.wrench_feedforward,
            held_torque=_none_or(c.held_torque),
            touch_speed=_none_or(c.touch_speed),
            braking=c.braking,
            force_integral=_none_or(c.force_integral),
            joint_friction=friction if in_model and friction.has_joint_friction else None,
            **extra,
        )


def estimates_stiffness(c: ControllerSection, mode: str, surface: Surface) -> bool:
    """Whether the controller estimates the surface stiffness (``stiffness_estimate``).

    As given, or for ``"auto"`` (the default): in sampled mode against one plane, as the
    told surface is (not a curved surface, several planes or an estimated normal).
    """
    if not isinstance(c.stiffness_estimate, str):
        return bool(c.stiffness_estimate)
    curved = isinstance(surface, CurvedSurface) or c.normal_estimate is not None
    return mode == "sampled" and surface.p == 1 and not curved


def _nominal(
    scenario: Scenario, model: RobotModel, armature: np.ndarray | None
) -> RobotModel | None:
    """The nominal model the compensator uses (with the model's rotor inertias), or None."""
    if scenario.controller.compensator not in USES_NOMINAL:
        return None
    nominal = scenario_nominal(scenario, model)
    return nominal if armature is None else nominal.copy(armature)


def _kd(c: ControllerSection, model: RobotModel, posture: Any) -> np.ndarray | None:
    """``Kd`` as the file gives it: a gain, ``kd_inertia M(q0)``, or None (derived)."""
    if c.kd is not None:
        return gain_matrix(c.kd, model.nv, "kd")
    if c.kd_inertia is not None:
        return c.kd_inertia * model.terms(posture, np.zeros(model.nv)).M
    return None


def _network(scenario: Scenario, model: RobotModel, surface: Surface, d: Defaults) -> Network:
    """``[network]``: the keys given, the derived learning rates, gain and scale for the rest."""
    net = scenario.network
    with blame(scenario, "network"):
        kwargs = section_kwargs(
            scenario, "network", exclude=("output_scale", "input_scale", "fw", "gv", "weights")
        )
        network = Network(
            2 * model.nv + model.nq + surface.p,
            model.nv,
            Fw=d.fw if net.fw is None else net.fw,
            Gv=d.gv if net.gv is None else net.gv,
            output_gain=d.output_gain if net.output_scale == "inertia" else None,
            input_scale=d.input_scale if net.input_scale == "force" else None,
            **kwargs,
        )
        if net.weights is not None:  # a warm start from what a run learned
            try:
                learned = read_learned(scenario.base_dir / net.weights, model.joint_names)
            except RunFileError as exc:
                raise ConfigurationError(str(exc), param="weights") from exc
            network.warm_start(learned)
        return network


def _controller_surface(surface: Surface, scale: float, estimate: float | None) -> Surface:
    """The controller's surface: the true one with its stiffness times ``scale``.

    With ``estimate``, the tangent plane at the start, its normal estimated online
    ([`EstimatedNormal`][hybridnn.control.normal_estimate.EstimatedNormal]).
    """
    if estimate is not None:
        told = surface.tangent() if isinstance(surface, CurvedSurface) else surface.planes[0]
        if surface.p != 1:
            raise ConfigurationError(
                "an estimated normal needs one force direction", param="normal_estimate"
            )
        plane = PlaneSurface(told.point, told.normal, told.stiffness * scale)
        return EstimatedNormal(plane, estimate)
    if isinstance(surface, CurvedSurface):
        return surface.with_stiffness(surface.stiffness * scale)
    scaled = [PlaneSurface(pl.point, pl.normal, pl.stiffness * scale) for pl in surface.planes]
    return scaled[0] if isinstance(surface, PlaneSurface) else Planes(scaled)


def _none_or(value: Any) -> Any:
    """A key's value, with the word ``"none"`` as None."""
    return None if value == "none" else value


def check_scenario_stability(
    scenario: Scenario,
    ctrl: HybridController,
    robot: RobotModel,
    surface: Surface,
    q0: np.ndarray,
) -> None:
    """Refuse a scenario whose gains and steps cannot give a stable loop (before simulating).

    Raises:
        ScenarioError: naming the key, the joint, the rate and a value that works.
    """
    sim = scenario.simulation
    rest = np.zeros(robot.nv)
    M0 = robot.terms(q0, rest).M
    J = robot.task_kinematics(q0, rest)[0]
    net = ctrl.network
    fw = None if net is None else float(np.linalg.eigvalsh(net.Fw)[-1])
    loops = [  # one per plane: its normal's contact mode, its stiffness
        Loop(
            M0=M0,
            kd=ctrl.Kd,
            lam=ctrl.lam,
            period=ctrl.period if sim.mode == "sampled" else None,
            dt=sim.dt,
            normal_row=pl.task_normal(robot.task) @ J,
            stiffness=pl.stiffness,
            fw=fw,
            hidden=HIDDEN_UNITS if net is None else net.hidden,
            output_gain=None if net is None else net.output_gain,
            joint_names=tuple(robot.joint_names),
        )
        for pl in surface.planes
    ]
    with blame(scenario, "controller", "network", "surface", "simulation"):
        for loop in loops:
            check_stability(loop)
    with blame(scenario, "controller"):
        _check_first_step(ctrl, robot, surface, q0)


#: Without the soft start, a first command further from the controller's holding torque
#: than this many control periods of the torque-rate limit is refused: the limited loop
#: winds up (measured: the paper's start under a 2e4 N m/s limit ends 425 N off its force).
#: It is 1 / (k T): the time the derived Kd takes to bring r down.
MAX_LIMITED_STEPS = 10


def _check_first_step(
    ctrl: HybridController, robot: RobotModel, surface: Surface, q0: np.ndarray
) -> None:
    """Refuse a start whose first torque steps further than the rate limit can follow.

    The step is measured from the controller's own holding torque: its command at ``q0``
    with the reference velocity ramped to zero (what the soft start's first command is).
    """
    rate = ctrl.torque_rate_limit
    if rate is None or ctrl.soft_start > 0.0:
        return
    m = ctrl.measurement(0.0, q0, np.zeros(robot.nv), surface.forces(robot.kinematics(q0)[0]))
    held = ctrl.limits.held
    ctrl.limits.start_from(None)  # the commands as the law asks them, not yet limited
    try:
        tau = ctrl.evaluate(m).tau
        ctrl.soft_start = 1.0  # evaluated at its start: s = 0, the holding command
        hold = ctrl.evaluate(m).tau
    finally:
        ctrl.soft_start = 0.0
        ctrl.limits.start_from(held)
    step = np.abs(tau - hold)
    periods = step / (rate * ctrl.period)
    j = int(np.argmax(periods))
    if periods[j] > MAX_LIMITED_STEPS:
        raise ConfigurationError(
            f"the first command steps {step[j]:.4g} N m on joint {robot.joint_names[j]!r} away "
            f"from the torque that holds the arm, {periods[j]:.0f} control periods of the "
            f"torque-rate limit ({rate[j]:.4g} N m/s); keep the soft start (omit soft_start) "
            'or set torque_rate_limit = "none"',
            param="soft_start",
        )
