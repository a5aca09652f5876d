"""A wrist force/torque sensor and the tool below it: what it reads, and the contact from it.

The sensor is a frame ``S`` rigidly fixed to a link: a named frame of the arm and a
placement from it. A tool hangs below it, a rigid body of mass ``m``, centre of mass ``c``
and rotational inertia ``I_c`` (about ``c``, in ``S``'s axes): its spatial inertia ``I``
in ``S``. The sensor reads the wrench the tool exerts on it, in ``S``'s axes, about ``S``'s
origin (force first). Newton-Euler for the tool (Featherstone's spatial form, Pinocchio's
conventions: ``v_S``, ``a_S`` the frame's spatial velocity and acceleration in ``S``):

    w_read = I (g_S - a_S) - v_S x* (I v_S) - X_S* w_c                      (1)

with ``g_S = (R_S^T g, 0)`` gravity as a spatial acceleration, ``w_c`` the wrench the tool
exerts on the surface (world axes, about the tool point, as the plants give it) and
``X_S*`` its transport to ``S``. At rest out of contact, (1) is the weight of
[`hybridnn.model.tool`][hybridnn.model.tool]'s identification. [`WristMount.contact_wrench`][]
inverts (1): the contact wrench from a reading, once the tool's own wrench is removed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from hybridnn._checks import positive, vector
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.robot import RobotModel


@dataclass(frozen=True)
class Tool:
    """A rigid tool below the sensor.

    Attributes:
        mass: Its mass [kg].
        com: Its centre of mass in the sensor frame [m] ``(3,)``.
        inertia: Its principal moments about the centre of mass, along the sensor's axes
            [kg m^2] ``(3,)``.
    """

    mass: float = 0.0
    com: tuple[float, ...] = (0.0, 0.0, 0.0)
    inertia: tuple[float, ...] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        positive(self.mass, "tool_mass", allow_zero=True)
        vector(self.com, 3, "tool_com")
        moments = vector(self.inertia, 3, "tool_inertia")
        if np.any(moments < 0.0):
            raise ConfigurationError(
                f"tool_inertia must be >= 0 on each axis, got {list(self.inertia)}",
                param="tool_inertia",
            )

    def spatial(self) -> pin.Inertia:
        """Its spatial inertia in the sensor frame (Pinocchio)."""
        return pin.Inertia(
            float(self.mass), np.asarray(self.com, dtype=float), np.diag(self.inertia)
        )


@dataclass
class WristMount:
    """A sensor at ``frame`` of ``robot`` (placed ``xyz``, ``rpy`` from it), a tool below it.

    Args:
        robot: The arm (its kinematics; the mount keeps its own ``pin.Data``).
        frame: A frame of the arm's model (default: the task's tool frame).
        xyz: The sensor's origin in ``frame`` [m].
        rpy: Its orientation from ``frame`` (roll, pitch, yaw) [rad].
        tool: The tool below it.

    Raises:
        ConfigurationError: for a frame the model does not have.
    """

    robot: RobotModel
    frame: str | None = None
    xyz: npt.ArrayLike = (0.0, 0.0, 0.0)
    rpy: npt.ArrayLike = (0.0, 0.0, 0.0)
    tool: Tool = field(default_factory=Tool)

    def __post_init__(self) -> None:
        model = self.robot.model
        fid = self.robot.frame_id if self.frame is None else model.getFrameId(self.frame)
        if fid >= model.nframes:
            names = ", ".join(f.name for f in model.frames)
            raise ConfigurationError(
                f"sensor frame {self.frame!r} is not in the arm's model; its frames: {names}",
                param="frame",
            )
        f = model.frames[fid]
        local = pin.SE3(pin.rpy.rpyToMatrix(vector(self.rpy, 3, "rpy")), vector(self.xyz, 3, "xyz"))
        self.joint = int(f.parentJoint)
        self.placement = f.placement * local  # jMs: the sensor in its joint's frame
        self.inertia = self.tool.spatial()
        self._data = model.createData()

    def payload(self) -> tuple[int, pin.Inertia]:
        """The tool as a body of the arm: ``(joint, inertia in the joint's frame)``."""
        return self.joint, self.placement.act(self.inertia)

    def _kinematics(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray
    ) -> tuple[pin.SE3, pin.Motion, pin.Motion, np.ndarray]:
        """``oMs``, ``v_S``, ``a_S`` and the tool point in the world."""
        r, d = self.robot, self._data
        pin.forwardKinematics(r.model, d, q, v, a)
        jMs = self.placement
        oMs = d.oMi[self.joint] * jMs
        tool = pin.updateFramePlacement(r.model, d, r.frame_id).translation.copy()
        return oMs, jMs.actInv(d.v[self.joint]), jMs.actInv(d.a[self.joint]), tool

    def rotation(self, q: np.ndarray) -> np.ndarray:
        """The sensor frame's rotation in the world at ``q`` ``(3, 3)``."""
        rest = np.zeros(self.robot.nv)
        return self._kinematics(q, rest, rest)[0].rotation.copy()

    def tool_wrench(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """The wrench the tool's weight and motion put on the sensor, ``S`` axes ``(6,)``."""
        oMs, v_s, a_s, _ = self._kinematics(q, v, a)
        return self._own(oMs, v_s, a_s)

    def _own(self, oMs: pin.SE3, v_s: pin.Motion, a_s: pin.Motion) -> np.ndarray:
        g_s = pin.Motion(oMs.rotation.T @ self.robot.gravity, np.zeros(3))
        inertia = self.inertia
        return np.asarray((inertia * (g_s - a_s) - v_s.cross(inertia * v_s)).vector)

    def reading(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray, contact: np.ndarray | None
    ) -> np.ndarray:
        """Eq. (1): what a perfect sensor reads with the contact wrench ``contact`` ``(6,)``."""
        oMs, v_s, a_s, tool = self._kinematics(q, v, a)
        out = self._own(oMs, v_s, a_s)
        if contact is not None:
            at_tool = pin.Force(np.asarray(contact[:3]), np.asarray(contact[3:]))
            out -= oMs.actInv(pin.SE3(np.eye(3), tool).act(at_tool)).vector
        return out

    def contact_wrench(
        self,
        q: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        reading: np.ndarray,
        *,
        own: bool = True,
    ) -> np.ndarray:
        """The contact wrench (world axes, about the tool point) from a zeroed reading.

        Args:
            q: Configuration.
            v: Joint velocity.
            a: Joint acceleration (an estimate).
            reading: The sensor's reading less its offset, ``S`` axes ``(6,)``.
            own: Remove the tool's own wrench (gravity and inertia); without, the reading
                is taken for the contact alone.
        """
        return self.contact(q, v, a, reading, own=own)[0]

    def contact(
        self,
        q: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        reading: np.ndarray,
        *,
        own: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """[`contact_wrench`][]'s wrench ``(6,)`` and the tool point it is about ``(3,)`` [m].

        The tool point is where a curved surface's local normal is taken (the contact's
        normal at the tool, [`WristCompensation`][hybridnn.control.wrist.WristCompensation]).
        """
        oMs, v_s, a_s, tool = self._kinematics(q, v, a)
        w_s = (self._own(oMs, v_s, a_s) if own else 0.0) - np.asarray(reading, dtype=float)
        in_world = oMs.act(pin.Force(w_s))
        return np.asarray(pin.SE3(np.eye(3), tool).actInv(in_world).vector), tool
