"""MuJoCo as a second physics engine, behind the plant interface.

[`MujocoPlant`][] builds a MuJoCo model from the same URDF as the controller's
Pinocchio model (visuals and collisions dropped, locked joints welded at their locked
value, rotational inertias bounded away from zero as MuJoCo needs), adds the surface as
MuJoCo geoms (planes, or a sphere, a cylinder, a height field:
[`hybridnn.simulation.mujoco_surfaces`][hybridnn.simulation.mujoco_surfaces]) and the
tool as a small sphere, and lets MuJoCo's constraint solver make the contact force.

The contact is calibrated so that its static stiffness is the surface's ``K``. MuJoCo's
soft contact, in static equilibrium, pushes back with ``f = a_ref / R`` where
``a_ref = -k d r`` (``k = k_s / d^2`` with ``solref = (-k_s, -b_s)``), ``d`` the impedance
(``solimp`` with ``dmin = dmax = d``) and ``R = (1 - d) A / d``, ``A`` MuJoCo's
approximate inverse inertia of the tool body along the normal (``body_invweight0``). So
``k_s = K (1 - d) A`` gives ``f = K r``; a small ``d`` makes the force depend on the
penetration alone (not on the arm's free acceleration). `MujocoPlant.calibration`
checks it at the start: the tool pushed into the plane with ``K r`` in static equilibrium
must feel ``K r`` back; the result is stored with the run.

Friction is MuJoCo's own: an elliptic cone (``condim = 3``) with the surface's ``mu``, its
soft friction made stiff by a large ``impratio``. Joint damping, Coulomb friction and
armature are MuJoCo's ``dof_damping``, ``dof_frictionloss`` (a dry-friction constraint,
not the built-in plant's smooth ``tanh``) and ``dof_armature``. Requires the ``mujoco``
extra (``pip install 'hybridnn[mujoco]'``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from hybridnn.exceptions import ConfigurationError
from hybridnn.model.friction import NO_FRICTION, Friction
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import Surface
from hybridnn.simulation.faults import NO_FAULTS, Faults
from hybridnn.simulation.mujoco_surfaces import add_surface, calibration_shift, contact_normals
from hybridnn.simulation.plant import ArmPlant, Contact

#: MuJoCo integrators by scenario name.
INTEGRATORS = ("RK4", "Euler", "implicitfast")
#: Damping ratio of the contact's normal spring (MuJoCo's friction needs some damping).
CONTACT_DAMPING = 0.05
#: The surface's contact priority over the tool's (0): a contact takes its plane's solref,
#: solimp and friction (each plane has its stiffness). MuJoCo 4.2 removed the per-geom
#: `solmix` (the mixing rule is now the model's `option.solmix`); a geom's `priority`, which
#: every MuJoCo 3.x and 4.x has, picks one geom's parameters outright.
SURFACE_PRIORITY = 1
#: Radius of the tool's contact sphere [m] (the plane is shifted by it).
TOOL_RADIUS = 1e-3
#: The start check refuses a contact whose static force misses K d by more than this.
MAX_CONTACT_ERROR = 0.05
#: Rotational inertias and masses below these are raised to them (MuJoCo refuses zero).
MIN_INERTIA = 1e-9
MIN_MASS = 1e-9


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - the extra is installed in CI
        raise ConfigurationError(
            'the MuJoCo plant needs the mujoco package: pip install "hybridnn[mujoco]"',
            param="plant",
        ) from exc
    return mujoco


def _bare_urdf(xml: str) -> str:
    """The URDF without visual and collision elements (MuJoCo needs no meshes)."""
    from lxml import etree

    root = etree.fromstring(xml.encode())
    for tag in ("visual", "collision"):
        for el in list(root.iter(tag)):
            el.getparent().remove(el)
    return etree.tostring(root).decode()


class MujocoPlant(ArmPlant):
    """The arm simulated by MuJoCo against a plane, the contact calibrated to ``K``.

    Args:
        robot: The arm (its URDF source is read; locked joints are welded).
        surface: The surface: a plane or several (one plane geom each, its own stiffness).
        faults: Only the sensor's faults (noise, bias, delay, a 6-axis sensor); the
            surface step, a finite surface and a payload are refused.
        friction: The surface's ``mu`` and the joints' viscous and Coulomb friction.
        dt: MuJoCo's time step [s] (the simulation's integration step).
        integrator: ``"RK4"``, ``"Euler"`` (MuJoCo's semi-implicit default) or
            ``"implicitfast"``.
        impedance: The contact's constant impedance ``d`` (small: a spring).
        impratio: Friction-to-normal impedance ratio (large: little creep in stick).
        armature: Rotor inertia per joint [kg m^2] (None: none).

    Raises:
        ConfigurationError: for an unsupported fault, integrator or value, or a robot
            without a URDF source.
    """

    def __init__(
        self,
        robot: RobotModel,
        surface: Surface,
        faults: Faults = NO_FAULTS,
        friction: Friction = NO_FRICTION,
        *,
        dt: float = 1e-3,
        integrator: str = "RK4",
        impedance: float = 0.01,
        impratio: float = 100.0,
        armature: np.ndarray | None = None,
        payload: tuple[int, pin.Inertia] | None = None,
    ) -> None:
        mj = _mujoco()
        self.payload = payload  # a tool's body: (joint, its inertia in the joint's frame)
        if faults.step_time is not None or faults.surface_half_size is not None:
            raise ConfigurationError(
                "the mujoco plant has an infinite, fixed plane: no step_time or surface_half_size",
                param="plant",
            )
        if faults.payload_mass > 0.0:
            raise ConfigurationError("the mujoco plant has no payload fault", param="plant")
        if integrator not in INTEGRATORS:
            raise ConfigurationError(
                f"unknown integrator {integrator!r}; valid: {', '.join(INTEGRATORS)}",
                param="integrator",
            )
        if not 0.0 < impedance < 1.0:
            raise ConfigurationError(f"impedance must be in (0, 1), got {impedance!r}")
        self.mj = mj
        self.robot, self.surface, self.faults, self.friction = robot, surface, faults, friction
        self.nq, self.nv, self.p = robot.nq, robot.nv, surface.p
        self.integrator, self.impedance, self.impratio = integrator, impedance, impratio
        self.model = self._build(dt, armature)
        self.data = mj.MjData(self.model)
        self._tau = np.zeros(self.nv)
        self._map_joints()
        self._calibrate()

    # ------------------------------------------------------------------ building
    def _build(self, dt: float, armature: np.ndarray | None) -> Any:
        mj, robot, s = self.mj, self.robot, self.surface
        spec = mj.MjSpec.from_string(_bare_urdf(robot.urdf_text()))
        spec.compiler.boundmass = MIN_MASS
        spec.compiler.boundinertia = MIN_INERTIA
        full = robot.full_model
        for name in robot.locked_joints:  # welded at the locked value
            joint = spec.joint(name)
            value = float(robot.locked_configuration[full.idx_qs[full.getJointId(name)]])
            body = joint.parent
            axis = np.asarray(joint.axis, dtype=float)
            if joint.type == mj.mjtJoint.mjJNT_HINGE:
                q = np.zeros(4)
                mj.mju_axisAngle2Quat(q, axis, value)
                out = np.zeros(4)
                mj.mju_mulQuat(out, np.asarray(body.quat, dtype=float), q)
                body.quat = out
            else:
                R = pin.Quaternion(*np.asarray(body.quat, dtype=float)).toRotationMatrix()
                body.pos = np.asarray(body.pos, dtype=float) + R @ (axis * value)
            spec.delete(joint)
        locked = set(robot.locked_joints)
        for eq in list(spec.equalities):  # a URDF <mimic> of a locked joint
            if {eq.name1, eq.name2} & locked:
                spec.delete(eq)
        if self.payload is not None:  # a tool fixed to a joint's body (a wrist sensor's)
            joint, inertia = self.payload
            body = spec.joint(robot.model.names[joint]).parent.add_body()
            body.name, body.explicitinertial = "hybridnn_tool_body", True
            # At the joint's origin, its centre of mass the inertial frame's offset (a body
            # placed at the com was fused into its parent with the com offset twice).
            body.pos, body.mass = np.zeros(3), float(inertia.mass)
            body.ipos = np.asarray(inertia.lever)
            I = np.asarray(inertia.inertia)  # noqa: E741 - about the com, the joint's axes
            body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
        frame = robot.model.frames[robot.frame_id]
        parent = robot.model.names[frame.parentJoint]
        tool_body = spec.joint(parent).parent
        tool = tool_body.add_geom()
        tool.type = mj.mjtGeom.mjGEOM_SPHERE
        tool.size = [TOOL_RADIUS, 0.0, 0.0]
        tool.pos = frame.placement.translation
        tool.name = "hybridnn_tool"
        planes = add_surface(mj, spec, s, TOOL_RADIUS)
        mu = self.friction.mu
        for i, g in enumerate((tool, *planes)):  # the plane has priority: its friction
            g.condim = 3 if mu > 0.0 else 1
            g.friction = [0.0 if g is tool else self.friction.mu_of(i - 1), 0.0, 0.0]
            g.solimp = [self.impedance, self.impedance, 0.001, 0.5, 2.0]
            g.margin = 0.0
            g.priority = 0 if g is tool else SURFACE_PRIORITY  # each plane's solref rules
        ours = {"hybridnn_tool", *(f"hybridnn_surface_{i}" for i in range(s.p))}
        for g in spec.geoms:  # only the tool touches the surface
            if g.name not in ours:
                g.contype, g.conaffinity = 0, 0
        spec.option.timestep = dt
        spec.option.gravity = robot.gravity
        spec.option.integrator = {
            "RK4": mj.mjtIntegrator.mjINT_RK4,
            "Euler": mj.mjtIntegrator.mjINT_EULER,
            "implicitfast": mj.mjtIntegrator.mjINT_IMPLICITFAST,
        }[self.integrator]
        spec.option.cone = mj.mjtCone.mjCONE_ELLIPTIC
        spec.option.impratio = self.impratio
        model = spec.compile()
        self._tool_geom = model.geom("hybridnn_tool").id
        self._plane_geoms = [model.geom(f"hybridnn_surface_{i}").id for i in range(s.p)]
        self._tool_body = int(model.geom_bodyid[self._tool_geom])
        # k_s = K (1 - d) A: the static stiffness of the contact is K (module docstring);
        # b_s: a light normal damping (zeta = CONTACT_DAMPING on the inertia 1 / A), which is
        # also what lets MuJoCo's friction rows brake a slip (their reference is -B v).
        A = float(model.body_invweight0[self._tool_body, 0])
        for g, pl in zip(self._plane_geoms, s.planes, strict=True):  # (a curved one's tangent)
            k_s = pl.stiffness * (1.0 - self.impedance) * A
            c = 2.0 * CONTACT_DAMPING * np.sqrt(pl.stiffness / A)
            model.geom_solref[g] = [-k_s, -c * (1.0 - self.impedance) * A]
        self._dof_settings(model, armature)
        return model

    def _dof_settings(self, model: Any, armature: np.ndarray | None) -> None:
        f = self.friction
        model.dof_damping[:] = 0.0 if f.joint_damping is None else np.asarray(f.joint_damping)
        model.dof_frictionloss[:] = 0.0 if f.joint_coulomb is None else np.asarray(f.joint_coulomb)
        model.dof_armature[:] = 0.0 if armature is None else np.asarray(armature)

    def _map_joints(self) -> None:
        """Pinocchio's configuration and velocity layout against MuJoCo's, joint by joint."""
        mj, pm = self.mj, self.robot.model
        self._joints: list[tuple[int, int, int, int]] = []  # (pin idx_q, nq, mj qpos, mj dof)
        for j in range(1, pm.njoints):
            mjj = self.model.joint(pm.names[j])
            kinds = (int(mj.mjtJoint.mjJNT_HINGE), int(mj.mjtJoint.mjJNT_SLIDE))
            if int(self.model.jnt_type[mjj.id]) not in kinds:
                raise ConfigurationError(f"joint {pm.names[j]!r}: only 1-dof joints in MuJoCo")
            self._joints.append(
                (
                    pm.idx_qs[j],
                    pm.nqs[j],
                    int(self.model.jnt_qposadr[mjj.id]),
                    int(self.model.jnt_dofadr[mjj.id]),
                )
            )
        self._dofs = np.array([d for *_, d in self._joints])
        if self.model.nv != self.nv:
            raise ConfigurationError(f"MuJoCo has {self.model.nv} dofs, Pinocchio {self.nv}")

    # ------------------------------------------------------------------ state
    def _set(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> None:
        d = self.data
        for iq, nq, adr, _ in self._joints:
            d.qpos[adr] = q[iq] if nq == 1 else np.arctan2(q[iq + 1], q[iq])
        d.qvel[self._dofs] = v
        d.qfrc_applied[self._dofs] = tau

    def _get(self) -> tuple[np.ndarray, np.ndarray]:
        d = self.data
        q = np.empty(self.nq)
        for iq, nq, adr, _ in self._joints:
            if nq == 1:
                q[iq] = d.qpos[adr]
            else:
                q[iq], q[iq + 1] = np.cos(d.qpos[adr]), np.sin(d.qpos[adr])
        return q, d.qvel[self._dofs].copy()

    def _contact_wrenches(self, normals: np.ndarray | None = None) -> np.ndarray:
        """The force the tool exerts on each plane ``(p, 3)``, from MuJoCo's contacts.

        Signed by ``normals`` (default: the contact's at the tool).
        """
        mj, m, d = self.mj, self.model, self.data
        out = np.zeros((len(self._plane_geoms), 3))
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if self._tool_geom not in (g1, g2):
                continue
            other = g2 if g1 == self._tool_geom else g1
            if other not in self._plane_geoms:
                continue
            mj.mj_contactForce(m, d, i, f6)
            frame = np.asarray(c.frame, dtype=float).reshape(3, 3)
            world = frame.T @ f6[:3]  # on geom2 from geom1, the normal from 1 to 2
            out[self._plane_geoms.index(other)] += world if g1 == self._tool_geom else -world
        if normals is None:
            normals = contact_normals(self.surface, self.data.geom_xpos[self._tool_geom])
        for row, n in zip(out, normals, strict=True):
            if row @ n < 0.0:  # it pushes into the surface
                row *= -1.0
        return out

    # ------------------------------------------------------------------ the interface
    def contact(self, q: np.ndarray, t: float, v: np.ndarray | None = None) -> Contact:
        """MuJoCo's contact force at ``(q, v)`` under the last torque (one ``mj_forward``)."""
        self._set(q, np.zeros(self.nv) if v is None else v, self._tau)
        self.mj.mj_forward(self.model, self.data)
        per_plane = self._contact_wrenches()
        position = self.data.geom_xpos[self._tool_geom].copy()
        normals = contact_normals(self.surface, position)
        forces = np.array([max(f @ n, 0.0) for f, n in zip(per_plane, normals, strict=True)])
        w = np.zeros(6)
        w[:3] = per_plane.sum(axis=0)
        return Contact(forces, position, None, w)

    def acceleration(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t: float, contact: Contact
    ) -> np.ndarray:
        """``q''`` from MuJoCo's forward dynamics, its contact solver included."""
        self._set(q, v, tau)
        self.mj.mj_forward(self.model, self.data)
        return self.data.qacc[self._dofs].copy()

    def step(
        self,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray,
        t: float,
        dt: float,
        contact: Contact | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One MuJoCo step of ``dt`` under ``tau`` (its own integrator)."""
        if dt != self.model.opt.timestep:
            self.model.opt.timestep = dt
        self._tau = np.asarray(tau, dtype=float).copy()
        self._set(q, v, self._tau)
        self.mj.mj_step(self.model, self.data)
        return self._get()

    def describe(self) -> dict[str, Any]:
        """The arm, the surface and the plant: engine, integrator, the contact's check."""
        return {
            **super().describe(),
            "plant": {
                "engine": "mujoco",
                "mujoco": self.mj.__version__,
                "integrator": self.integrator,
                "impedance": self.impedance,
                "impratio": self.impratio,
                "friction": self.friction.mu,
                "contact_check": self.calibration,
            },
        }

    # ------------------------------------------------------------------ calibration
    def _calibrate(self, depth: float = 2e-3) -> None:
        """Check each plane's static stiffness: ``depth`` in, pushed with ``K depth``.

        In static equilibrium, with the other planes moved away. The planes are moved for
        the check (not the arm), then put back; the worst plane gives ``force``,
        ``expected`` and ``relative_error``.
        """
        mj, m, d = self.mj, self.model, self.data
        q = self.robot.reference_configuration
        zero = np.zeros(self.nv)
        self._set(q, zero, zero)
        mj.mj_forward(m, d)
        tool = d.geom_xpos[self._tool_geom].copy()
        saved = m.geom_pos[self._plane_geoms].copy()
        J = np.zeros((3, m.nv))
        mj.mj_jacGeom(m, d, J, None, self._tool_geom)
        checks = []
        for i, pl in enumerate(self.surface.planes):  # (a curved surface's tangent)
            for j, other in enumerate(self.surface.planes):  # the others 1 m out of reach
                m.geom_pos[self._plane_geoms[j]] = saved[j] + other.normal
            expected = pl.stiffness * depth
            shift = calibration_shift(self.surface, i, tool, depth)
            m.geom_pos[self._plane_geoms[i]] = saved[i] + shift
            mj.mj_forward(m, d)
            d.qfrc_applied[:] = d.qfrc_bias + J.T @ (expected * pl.normal)
            mj.mj_forward(m, d)
            force = float(self._contact_wrenches(self.surface.normals)[i] @ pl.normal)
            checks.append((abs(force - expected) / expected, force, expected))
        m.geom_pos[self._plane_geoms] = saved
        d.qfrc_applied[:] = 0.0
        error, force, expected = max(checks)
        self.calibration = {
            "penetration": depth,
            "force": force,
            "expected": expected,
            "relative_error": error,
        }
        if error > MAX_CONTACT_ERROR:
            raise ConfigurationError(
                f"MuJoCo's contact with this {self.surface.to_dict()['type']} does not give "
                f"its stiffness: pushed {1e3 * depth:g} mm in it answers {force:.3g} N where "
                f"K d = {expected:.3g} N; use the built-in plant",
                param="plant",
            )
