"""The plants of a scenario (the built-in one, MuJoCo), its friction and its rotor inertias."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hybridnn._checks import positive, vector
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.friction import Friction
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import Surface
from hybridnn.scenarios.registry import PlantContext
from hybridnn.scenarios.scenario import Scenario, blame, section_kwargs
from hybridnn.simulation.plant import PinocchioPlant, Plant

#: The largest ``rate * dt`` accepted for the regularised friction's slip (RK4's real
#: axis reaches 2.78).
MAX_SLIP_STEP = 2.0
#: The smallest derived slip speed [m/s].
MIN_SLIP_SPEED = 1e-3


def urdf_or_value(value: Any, urdf: Any, key: str) -> Any:
    """A per-joint key's value: a number or list as given, ``"urdf"`` -> ``urdf``, ``"none"``.

    Raises:
        ConfigurationError: for another string.
    """
    if not isinstance(value, str):
        return value
    if value not in ("urdf", "none"):
        raise ConfigurationError(
            f'{value!r}: a number, a list of numbers, "urdf" or "none"', param=key
        )
    return urdf if value == "urdf" else None


def _per_joint(value: Any, urdf: np.ndarray, robot: RobotModel, key: str) -> np.ndarray | None:
    """A joint key's values ``(nv,)``, each >= 0 (see [`urdf_or_value`][]), or None."""
    value = urdf_or_value(value, urdf, key)
    if value is None:
        return None
    return _joint_values(value, robot, key)


def _joint_values(value: Any, robot: RobotModel, key: str) -> np.ndarray:
    """A number or one per joint, as ``(nv,)`` values >= 0.

    Raises:
        ConfigurationError: naming ``key``, for a list of the wrong length or a bad value.
    """
    try:
        out = np.broadcast_to(np.asarray(value, dtype=float), (robot.nv,)).copy()
    except ValueError as exc:
        raise ConfigurationError(
            f"{key} must be a number or {robot.nv} numbers, got {value!r}", param=key
        ) from exc
    for i, x in enumerate(out):
        positive(x, f"{key}[{i}]", allow_zero=True)
    return out


def scenario_friction(
    scenario: Scenario, robot: RobotModel, surface: Surface, q0: np.ndarray, force_max: float
) -> Friction:
    """The surface's and the joints' friction of a scenario.

    The surface friction's slip speed, if not given, is the smallest (from 1 mm/s up) with
    which the drag below it damps the tool no faster than ``1 / dt``.

    Raises:
        ScenarioError: naming the key of a bad value.
    """
    j, s = scenario.joints, scenario.surface
    with blame(scenario, "joints"):
        damping = _per_joint(j.damping, robot.model.damping, robot, "damping")
        coulomb = _per_joint(j.friction, robot.model.friction, robot, "friction")
    with blame(scenario, "surface"):
        plane_mu: tuple[float, ...] | None = None
        if isinstance(s.friction, list):  # one per plane
            if len(s.friction) != surface.p:
                raise ConfigurationError(
                    f"{len(s.friction)} values for {surface.p} planes (one per plane, or a number)",
                    param="friction",
                )
            plane_mu = tuple(positive(x, "friction", allow_zero=True) for x in s.friction)
            mu = max(plane_mu)
        else:
            mu = positive(s.friction, "friction", allow_zero=True)
        slip = s.slip_speed
        if slip is None:
            dt = scenario.simulation.dt
            slip = max(MIN_SLIP_SPEED, mu * force_max * dt / tangent_mass(robot, surface, q0))
        return Friction(
            mu=mu,
            plane_mu=plane_mu,
            slip_speed=slip,
            joint_damping=None if damping is None else tuple(damping.tolist()),
            joint_coulomb=None if coulomb is None else tuple(coulomb.tolist()),
            joint_slip_speed=j.slip_speed,
        )


def tangent_mass(robot: RobotModel, surface: Surface, q0: np.ndarray) -> float:
    """The tool's lightest inertia along the surface at ``q0`` [kg]."""
    rest = np.zeros(robot.nv)
    J = robot.task_kinematics(q0, rest)[0]
    N = surface.task_normals(robot.task)
    P = np.eye(N.shape[1]) - N.T @ np.linalg.pinv(N.T)
    P[3:, :] = 0.0  # translations only
    inv = P @ J @ np.linalg.solve(robot.terms(q0, rest).M, J.T) @ P
    largest = float(np.linalg.eigvalsh(inv)[-1])
    return 1.0 / largest if largest > 1e-12 else math.inf  # inf: no direction left to slide


def scenario_armature(scenario: Scenario, robot: RobotModel) -> np.ndarray | None:
    """The rotor inertias of a scenario ``(nv,)`` [kg m^2], or None."""
    value = scenario.joints.armature
    if value is None:
        return None
    with blame(scenario, "joints"):
        arm = _joint_values(value, robot, "armature")
        vector(arm, robot.nv, "armature")  # finite
    return arm


def pinocchio_plant(ctx: PlantContext) -> Plant:
    """``plant = "pinocchio"``: the built-in plant (ABA and RK4, the spring of Eq. 5).

    Raises:
        ScenarioError: for a surface friction too stiff for the step ([`check_slip_step`][]).
    """
    check_slip_step(ctx.scenario, ctx.robot, ctx.surface, ctx.q0, ctx.friction, ctx.force_max)
    arm = ctx.robot.copy(ctx.armature) if ctx.armature is not None else ctx.robot
    return PinocchioPlant(arm, ctx.surface, ctx.faults, ctx.friction)


def mujoco_plant(ctx: PlantContext) -> Plant:
    """``plant = "mujoco"``: MuJoCo from the same URDF (the ``mujoco`` extra)."""
    from hybridnn.simulation.mujoco_plant import MujocoPlant

    sensor = ctx.scenario.sensor  # a wrist sensor's tool: a body of the arm in MuJoCo too
    payload = sensor.mount(ctx.robot).payload() if sensor.wrist else None
    with blame(ctx.scenario, "mujoco", "simulation", "faults", "surface"):
        return MujocoPlant(
            ctx.robot,
            ctx.surface,
            ctx.faults,
            ctx.friction,
            dt=ctx.scenario.simulation.dt,
            armature=ctx.armature,
            payload=payload,
            **section_kwargs(ctx.scenario, "mujoco"),
        )


def check_slip_step(
    scenario: Scenario,
    robot: RobotModel,
    surface: Surface,
    q0: np.ndarray,
    friction: Friction,
    force_max: float,
) -> None:
    """Refuse a regularised surface friction stiffer than the built-in plant's step.

    Below the slip speed the drag damps the tool at ``mu F / (s m)`` (``m`` the tool's
    lightest inertia along the surface); RK4 needs that rate times ``dt`` below 2.

    Raises:
        ScenarioError: naming ``[surface] slip_speed`` and a value that works.
    """
    if friction.mu == 0.0 or scenario.simulation.plant != "pinocchio":
        return
    mass = tangent_mass(robot, surface, q0)
    dt = scenario.simulation.dt
    rate = friction.slip_rate(force_max, mass)
    if rate * dt >= MAX_SLIP_STEP:
        works = friction.mu * force_max * dt / (0.5 * MAX_SLIP_STEP * mass)
        with blame(scenario, "surface"):
            raise ConfigurationError(
                f"below it the friction drag damps the tool ({mass:.3g} kg along the surface) "
                f"at {rate:.3g} 1/s, too fast for a {dt:g} s RK4 step (rate x dt < "
                f"{MAX_SLIP_STEP:g}); slip_speed >= {works:.3g} m/s works",
                param="slip_speed",
            )
