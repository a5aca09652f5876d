"""What a plant is, and the built-in one: the true arm pressing a compliant surface.

[`Plant`][] is the interface the simulator drives: the contact (force and tool point)
at a configuration, the joint accelerations under a torque (the state's derivative, for
continuous-time integration), one step of its own integrator (for sampled control), and
its force sensor. The state ``(q, q')`` is the simulator's; a plant is a function of it.

[`PinocchioPlant`][] integrates ``M q'' + C q' + G = tau - J^T Fbar`` (Eq. 1-2) with
Pinocchio's forward dynamics (ABA) and classical fourth-order Runge-Kutta, against a
unilateral compliant plane (Eq. 5), with the faults of
[`hybridnn.simulation.faults`][hybridnn.simulation.faults]. Force signs follow
[`hybridnn.control.interface`][hybridnn.control.interface].
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pinocchio as pin

from hybridnn.core import CorePlant, load, say_missing
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.curved import CurvedSurface
from hybridnn.model.friction import NO_FRICTION, Friction
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import Surface
from hybridnn.simulation.faults import NO_FAULTS, Faults
from hybridnn.simulation.kernels import (
    axpy,
    contact_drive,
    net_torque,
    plane_contact,
    rk4_finish,
    rk4_increment,
    stage_state,
)
from hybridnn.simulation.limits import arm_limits

if TYPE_CHECKING:
    from hybridnn.simulation.wrist_sensor import WristChannel

#: A force sensor, called once per control step: the true compressive force ``(p,)`` [N]
#: and the true contact wrench ``(6,)`` (or None) -> the measured force and the measured
#: wrench (None without a 6-axis sensor).
Sensor = Callable[[np.ndarray, np.ndarray | None], tuple[np.ndarray, np.ndarray | None]]


_NO_VELOCITY = np.zeros(0)


class Contact(NamedTuple):
    """The contact at one configuration and time.

    Attributes:
        force: True compressive force along each force direction ``(p,)`` [N].
        position: Tool point in the world ``(3,)`` [m].
        jacobian: Linear tool Jacobian ``(3, nv)``, if the plant computed it (reused by
            [`Plant.acceleration`][] at the same state).
        wrench: The wrench the tool exerts on the surface ``(6,)`` (world axes, force
            first: the normal force and the friction drag), where the plant gives one.
    """

    force: np.ndarray
    position: np.ndarray
    jacobian: np.ndarray | None = None
    wrench: np.ndarray | None = None


class Plant(ABC):
    """A simulated arm in contact, seen by the simulator through these methods only.

    A subclass sets the sizes and implements [`contact`][hybridnn.simulation.plant.Plant.contact]
    and [`acceleration`][hybridnn.simulation.plant.Plant.acceleration]; it may override
    [`step`][hybridnn.simulation.plant.Plant.step] with its own integrator,
    [`integrate`][hybridnn.simulation.plant.Plant.integrate] for joints whose configuration is not a
    plain vector, [`sensor`][hybridnn.simulation.plant.Plant.sensor] and
    [`describe`][hybridnn.simulation.plant.Plant.describe].

    Attributes:
        nq: Configuration size.
        nv: Number of joints.
        p: Number of force directions.
    """

    nq: int
    nv: int
    p: int = 1

    @abstractmethod
    def contact(self, q: np.ndarray, t: float, v: np.ndarray | None = None) -> Contact:
        """The true contact at configuration ``q``, time ``t`` [s] and joint velocity ``v``.

        Without ``v`` a plant may leave out what depends on it (friction).
        """

    @abstractmethod
    def acceleration(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t: float, contact: Contact
    ) -> np.ndarray:
        """Joint accelerations ``q''`` under torques ``tau`` with ``contact`` at ``(q, t)``."""

    def integrate(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``q (+) dq`` on the configuration manifold (a plain sum by default)."""
        return q + dq

    def step(
        self,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray,
        t: float,
        dt: float,
        contact: Contact | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One step of ``dt`` [s] under a constant torque (classical RK4 by default).

        Args:
            q: Configuration at ``t``.
            v: Joint velocity at ``t``.
            tau: Torques held over the step [N m].
            t: Time at the start of the step [s].
            dt: Step [s].
            contact: [`contact`][hybridnn.simulation.plant.Plant.contact] at ``(q, t)`` if already
                known.

        Returns:
            ``(q, v)`` at ``t + dt``.
        """
        integ = self.integrate

        def accel(qs: np.ndarray, vs: np.ndarray, ts: float) -> np.ndarray:
            return self.acceleration(qs, vs, tau, ts, self.contact(qs, ts, vs))

        c1 = contact if contact is not None else self.contact(q, t, v)
        a1 = self.acceleration(q, v, tau, t, c1)
        half = 0.5 * dt
        v2 = axpy(v, half, a1)
        a2 = accel(integ(q, half * v), v2, t + half)
        v3 = axpy(v, half, a2)
        a3 = accel(integ(q, half * v2), v3, t + half)
        v4 = axpy(v, dt, a3)
        a4 = accel(integ(q, dt * v3), v4, t + dt)
        q_next = integ(q, rk4_increment(v, v2, v3, v4, dt))
        return q_next, v + rk4_increment(a1, a2, a3, a4, dt)

    def sensor(self) -> Sensor | WristChannel:
        """A fresh force sensor for one run (a perfect one by default)."""
        return _perfect

    def describe(self) -> dict[str, Any]:
        """JSON-able description stored with a run, for viewers and metrics.

        ``robot`` (a [`RobotModel.spec`][]) and ``surface``, where the plant has them.
        """
        return {}


def _perfect(
    force: np.ndarray, wrench: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray | None]:
    return force, None


class ArmPlant(Plant):
    """What the plants of an arm against a surface share.

    The arm's configuration manifold, the faults' sensor, the description of the arm and
    the surface. A subclass sets ``robot`` ([`RobotModel`][]), ``surface`` and ``faults``.

    Attributes:
        wrist: Makes a fresh wrist sensor for a run, in place of the faults' sensor
            ([`hybridnn.simulation.wrist_sensor`][hybridnn.simulation.wrist_sensor]); None:
            none.
    """

    robot: RobotModel
    surface: Surface
    faults: Faults
    wrist: Callable[[], WristChannel] | None = None

    def integrate(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``q (+) dq`` on the arm's configuration manifold (Pinocchio)."""
        return self.robot.integrate(q, dq)

    def sensor(self) -> Sensor | WristChannel:
        """The wrist sensor, else the faults' sensor (noise, bias, delay, 6-axis or not), fresh."""
        if self.wrist is not None:
            return self.wrist()
        moving = isinstance(self.surface, CurvedSurface)  # its normal moves with the tool
        return self.faults.sensor(None if moving else self.surface.normals)

    def describe(self) -> dict[str, Any]:
        """The arm's spec (if it has a source), its joints' names and the surface.

        A subclass adds ``plant``.
        """
        robot = self.robot.spec() if self.robot.source is not None else None
        limits = arm_limits(self.robot)
        return {
            "robot": robot,
            "surface": self.surface.to_dict(),
            "joint_names": limits["joint_names"],
            "joint_limits": limits["joint_limits"],
            "joints": limits["joints"],  # per joint: kind and place in q (JointTable)
        }


class PinocchioPlant(ArmPlant):
    """The true arm (Pinocchio, ABA) in contact with a compliant plane, with optional faults.

    Args:
        robot: The true arm (with its rotor inertias, if any: [`RobotModel.copy`][]).
        surface: The true surface.
        faults: Contact loss, a finite surface, a payload, the sensor.
        friction: Coulomb friction on the surface, viscous and Coulomb friction in the
            joints ([`hybridnn.model.friction`][hybridnn.model.friction]).
    """

    def __init__(
        self,
        robot: RobotModel,
        surface: Surface,
        faults: Faults = NO_FAULTS,
        friction: Friction = NO_FRICTION,
    ) -> None:
        self.robot = robot
        self.surface = surface
        self.faults = faults
        self.friction = friction
        self.nq, self.nv, self.p = robot.nq, robot.nv, surface.p
        self._ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        planes = surface.planes
        # The kernels' view of the planes and the friction (empty arrays: none).
        self._planes = (
            np.array([pl.point for pl in planes], dtype=float).reshape(-1, 3),
            np.ascontiguousarray(surface.normals, dtype=float),
            np.array([pl.stiffness for pl in planes], dtype=float),
            np.array([friction.mu_of(i) for i in range(len(planes))], dtype=float),
        )
        self._half = -1.0 if faults.surface_half_size is None else faults.surface_half_size
        if isinstance(surface, CurvedSurface) and faults.surface_half_size is not None:
            raise ConfigurationError(
                "surface_half_size bounds a plane around its point: a curved surface has none",
                param="surface_half_size",
            )
        joints = friction.has_joint_friction
        none = np.zeros(0)
        self._joint_friction = (
            np.asarray(friction.joint_damping, dtype=float)
            if joints and friction.joint_damping
            else none,
            np.asarray(friction.joint_coulomb, dtype=float)
            if joints and friction.joint_coulomb
            else none,
            friction.joint_slip_speed,
        )
        self._core: CorePlant | None = None  # the compiled step, once made (None: Python)
        self._core_tried = False
        self._payload: pin.Model | None = None
        if faults.payload_mass > 0.0:
            # The same arm with a point mass at the tool: its own model and data.
            model = robot.model.copy()
            frame = model.frames[robot.frame_id]
            parent = frame.parentJoint if hasattr(frame, "parentJoint") else frame.parent
            model.inertias[parent] = model.inertias[parent] + pin.Inertia(
                faults.payload_mass, frame.placement.translation, np.zeros((3, 3))
            )
            self._payload = model
            self._payload_data = model.createData()

    def _planes_at(
        self, position: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The kernels' planes: the surface's, or a curved one's tangent plane at the tool."""
        if not isinstance(self.surface, CurvedSurface):
            return self._planes
        d, n, _ = self.surface.geometry(position)  # the contact at the tool's tangent plane
        return (position - d * n)[None, :], n[None, :], self._planes[2], self._planes[3]

    def contact(self, q: np.ndarray, t: float, v: np.ndarray | None = None) -> Contact:
        """Force, tool point, linear tool Jacobian and wrench: one kinematic pass.

        The wrench holds the normal force ``F n`` and, with ``v`` and friction, the drag
        along the tool's slip ([`Friction.surface_drag`][]).
        """
        r = self.robot
        J = pin.computeFrameJacobian(r.model, r.data, q, r.frame_id, self._ref)[:3]
        position = pin.updateFramePlacement(r.model, r.data, r.frame_id).homogeneous[:3, 3]
        out = np.empty(self.p + 6)
        plane_contact(
            position,
            J,
            _NO_VELOCITY if v is None else v,
            *self._planes_at(position),
            self.faults.surface_offset(t),
            self._half,
            self.friction.slip_speed,
            out,
        )
        forces, wrench = out[: self.p], out[self.p :]
        return Contact(forces, position, J, wrench)

    def step(
        self,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray,
        t: float,
        dt: float,
        contact: Contact | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """[`Plant.step`][]'s RK4, with fused stages on a vector configuration space.

        Where ``nq = nv`` (no continuous joint), each stage is one kinematic pass, one
        compiled contact-and-torque call and ABA: the same arithmetic in fewer calls.
        """
        if self.nq != self.nv or self._payload is not None:
            return super().step(q, v, tau, t, dt, contact)
        compiled = self.compiled()
        if compiled is not None:  # the same step in one compiled call
            shift = self.faults.surface_offset
            offsets = np.array([shift(t), shift(t + 0.5 * dt), shift(t + dt)])
            return compiled.step(q, v, tau, dt, offsets)
        c1 = contact if contact is not None else self.contact(q, t, v)
        a1 = self.acceleration(q, v, tau, t, c1)
        n, half = self.nq, 0.5 * dt
        x2 = stage_state(q, v, v, a1, half)
        a2 = self._stage(x2[:n], x2[n:], tau, t + half)
        x3 = stage_state(q, v, x2[n:], a2, half)
        a3 = self._stage(x3[:n], x3[n:], tau, t + half)
        x4 = stage_state(q, v, x3[n:], a3, dt)
        a4 = self._stage(x4[:n], x4[n:], tau, t + dt)
        out = rk4_finish(q, v, x2[n:], x3[n:], x4[n:], a1, a2, a3, a4, dt)
        return out[:n], out[n:]

    def compiled(self) -> CorePlant | None:
        """The compiled core's step (planes, ``nq = nv``, no payload), or None: Python's."""
        if self.nq != self.nv or self._payload is not None:
            return None
        if self._core is None and not self._core_tried:
            self._core_tried = True
            lib = load()
            if lib is None or isinstance(self.surface, CurvedSurface):
                if lib is None:
                    say_missing()
                return None
            r = self.robot
            damping, coulomb, slip = self._joint_friction
            self._core = CorePlant(
                lib,
                r.model,
                r.frame_id,
                self._planes,
                self._half,
                self.friction.slip_speed,
                damping,
                coulomb,
                slip,
            )
        return self._core

    def _stage(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t: float) -> np.ndarray:
        """``q''`` at an RK4 stage: `contact` and `acceleration` fused."""
        r = self.robot
        J6 = pin.computeFrameJacobian(r.model, r.data, q, r.frame_id, self._ref)
        H = pin.updateFramePlacement(r.model, r.data, r.frame_id).homogeneous
        offset, slip = self.faults.surface_offset(t), self.friction.slip_speed
        planes = self._planes_at(H[:3, 3])
        drive = contact_drive(
            H, J6, v, tau, *planes, offset, self._half, slip, *self._joint_friction
        )
        return r.forward_dynamics(q, v, drive)

    def acceleration(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t: float, contact: Contact
    ) -> np.ndarray:
        """``q''`` from ABA with the surface's reaction ``J^T f`` (Eq. 2) and joint friction.

        ``f`` is the contact's wrench force (normal force and drag); a contact without one
        (another plant's) pushes back along the normal only.
        """
        J = contact.jacobian
        if J is None:
            J = self.contact(q, t, v).jacobian
        assert J is not None  # this plant's contacts always carry it
        f = (
            contact.wrench[:3]
            if contact.wrench is not None
            else self.surface.normals.T @ contact.force
        )
        drive = net_torque(tau, J, f, v, *self._joint_friction)  # the surface pushes back
        if self._payload is not None and t >= self.faults.payload_time:
            return pin.aba(self._payload, self._payload_data, q, v, drive).copy()
        return self.robot.forward_dynamics(q, v, drive)

    def describe(self) -> dict[str, Any]:
        """The arm's spec (if it has a source), the surface and the plant's settings."""
        out = super().describe()
        out["plant"] = {
            "engine": "pinocchio",
            "friction": self.friction.mu,
            "joint_friction": self.friction.has_joint_friction,
            "armature": np.asarray(self.robot.model.armature).tolist(),
        }
        return out
