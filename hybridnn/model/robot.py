"""One arm: a Pinocchio model, its end-effector frame and task rows.

[`RobotModel`][] answers, for a state ``(q, q')``, everything the controller of
Kumar et al. (2011) needs of the arm (Eq. 1-4): the inertia matrix ``M``, the
Coriolis matrix ``C`` (the paper's ``V_m``), gravity ``G``, the task Jacobian
``J``, its time derivative ``J'`` and the task pose ``x``. All of it comes from
Pinocchio's own algorithms, evaluated once per state by [`RobotModel.terms`][].
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from hybridnn._checks import vector
from hybridnn.exceptions import ConfigurationError, RobotLoadError
from hybridnn.model.joints import JointTable
from hybridnn.model.terms import TASK_DIMS, RobotTerms, Task, polarization
from hybridnn.model.urdf import (
    LoadedURDF,
    RobotSource,
    check_inertias,
    load_urdf,
    lock_joints,
    reduce_configuration,
    resolve_frame,
)


def with_tool_point(model: pin.Model, frame: str, offset: np.ndarray) -> tuple[pin.Model, str]:
    """A copy of ``model`` with the frame ``<frame>_tool_point`` at ``offset`` in ``frame``'s axes.

    Raises:
        InvalidFrameError: for an unknown ``frame`` (lists the frames).
    """
    fid = resolve_frame(model, frame)
    base = model.frames[fid]
    name = f"{frame}_tool_point"
    model = model.copy()
    placement = base.placement * pin.SE3(np.eye(3), np.asarray(offset, dtype=float))
    model.addFrame(pin.Frame(name, base.parentJoint, fid, placement, pin.FrameType.OP_FRAME))
    return model, name


class RobotModel:
    """An arm for the hybrid force/position controller.

    Build one with [`from_urdf`][], [`from_urdf_string`][] or [`from_example_robot_data`][].
    Each instance owns its ``pin.Data``: use one instance per thread.

    Attributes:
        model: The (reduced, if joints are locked) Pinocchio model.
        frame: Name of the end-effector frame.
        task: ``"planar"``, ``"position"`` or ``"pose"``.
        m: Task dimension.
        nq: Configuration size.
        nv: Number of joints (velocity size), the paper's ``n``.
    """

    def __init__(
        self,
        model: pin.Model,
        frame: str,
        task: Task = "position",
        *,
        gravity: npt.ArrayLike | None = None,
        locked_joints: Sequence[str] = (),
        locked_configuration: npt.ArrayLike | None = None,
        source: RobotSource | None = None,
        tool_offset: npt.ArrayLike | None = None,
    ) -> None:
        """Wrap a Pinocchio model.

        Args:
            model: The full Pinocchio model (before locking joints).
            frame: End-effector frame name.
            task: Task rows: ``"planar"`` (world x, y), ``"position"`` or ``"pose"``.
            gravity: Gravity vector [m/s^2]; Pinocchio's default (0, 0, -9.81) if omitted.
            locked_joints: Joint names to lock (e.g. a gripper's fingers).
            locked_configuration: Full-model configuration the locked joints keep;
                the neutral configuration if omitted.
            source: Where the model came from (kept for viewers and saved runs).
            tool_offset: The tool point in ``frame``'s axes [m]: a tool the URDF does not
                have (a probe, a pad) whose tip is the task's point. A frame
                ``<frame>_tool_point`` is added there, on the same joint; None or zero: the
                frame itself.

        Raises:
            ConfigurationError: for an unknown task.
            InvalidFrameError: for an unknown frame (lists the frames).
            InvalidJointError: for an unknown locked joint (lists the joints).
        """
        if task not in TASK_DIMS:
            raise ConfigurationError(f"unknown task {task!r}; valid tasks: {', '.join(TASK_DIMS)}")
        self.source = source
        self.locked_joints = tuple(locked_joints)
        offset = np.zeros(3) if tool_offset is None else vector(tool_offset, 3, "tool_offset")
        self.tool_offset = offset
        self.full_model = model
        model, self.locked_configuration = lock_joints(
            model, self.locked_joints, locked_configuration
        )
        point = frame
        if np.any(offset):  # on the reduced model (its parent frame's name may be shared)
            model, point = with_tool_point(model, frame, offset)
        if model.nv == 0:
            raise RobotLoadError("the model has no movable joints (nv = 0): nothing to control")
        if gravity is not None:
            model.gravity = pin.Motion(np.r_[vector(gravity, 3, "gravity"), 0.0, 0.0, 0.0])
        frame_id = resolve_frame(model, point)
        check_inertias(model)
        if TASK_DIMS[task] > model.nv:
            raise ConfigurationError(
                f"a {task!r} task has {TASK_DIMS[task]} rows but the arm has {model.nv} "
                f"joint(s); choose a task of at most {model.nv} rows "
                f"({', '.join(t for t, m in TASK_DIMS.items() if m <= model.nv) or 'none'})",
                param="task",
            )
        self.model, self.data = model, model.createData()
        # The same arm without gravity, for the velocity terms of [`RobotModel.h`][].
        self._model_no_g = model.copy()
        self._model_no_g.gravity = pin.Motion.Zero()
        self._data_no_g = self._model_no_g.createData()
        self.frame, self.frame_id = frame, frame_id
        self.task: Task = task
        self.m = TASK_DIMS[task]
        self.nq, self.nv = model.nq, model.nv
        #: A sensible start configuration (example-robot-data's reference posture, else neutral).
        self.reference_configuration = pin.neutral(model)
        self._rows = slice(0, 2) if task == "planar" else slice(0, self.m)
        self._ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._lower = np.tril(np.ones((self.nv, self.nv), dtype=bool), -1)
        self._zero_v = np.zeros(self.nv)

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_loaded(
        cls, loaded: LoadedURDF, frame: str | None, task: Task = "position", **kwargs: Any
    ) -> RobotModel:
        """Wrap a parsed URDF (frame: its last frame if None); see [`RobotModel`][]."""
        model = loaded.model
        frame = model.frames[len(model.frames) - 1].name if frame is None else frame
        robot = cls(model, frame, task, source=loaded.source, **kwargs)
        if loaded.reference is not None and loaded.reference.shape == (model.nq,):
            # The same pose, each joint read inside its URDF range (whole turns added).
            reference = robot.reduce_configuration(loaded.reference)
            robot.reference_configuration = robot.joints.into_range(reference)
        return robot

    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        frame: str,
        task: Task = "position",
        *,
        package_dirs: Sequence[str] = (),
        **kwargs: Any,
    ) -> RobotModel:
        """Load a URDF file (meshes found in ``package_dirs``, else beside the file).

        Raises:
            RobotLoadError: if the file is missing or does not parse (with the parser's detail).
        """
        return cls.from_loaded(
            load_urdf("urdf", os.fspath(path), package_dirs), frame, task, **kwargs
        )

    @classmethod
    def from_urdf_string(
        cls,
        xml: str,
        frame: str,
        task: Task = "position",
        *,
        package_dirs: Sequence[str] = (),
        **kwargs: Any,
    ) -> RobotModel:
        """Load URDF text.

        Raises:
            RobotLoadError: if the text is empty or does not parse (with the parser's detail).
        """
        return cls.from_loaded(load_urdf("xml", xml, package_dirs), frame, task, **kwargs)

    @classmethod
    def from_example_robot_data(
        cls, name: str, frame: str | None = None, task: Task = "position", **kwargs: Any
    ) -> RobotModel:
        """Load an arm shipped by example-robot-data (``panda``, ``ur5``, ``xarm7``, ...).

        Its reference posture becomes `reference_configuration`.

        Args:
            name: The example-robot-data name.
            frame: End-effector frame; the loader's last frame if omitted.
            task: Task rows.
            **kwargs: Passed to [`RobotModel`][].

        Raises:
            UnknownRobotError: for a name example-robot-data does not have (lists them).
        """
        return cls.from_loaded(load_urdf("example-robot-data", name), frame, task, **kwargs)

    def spec(self) -> dict[str, Any]:
        """A JSON-able description from which `from_spec` rebuilds this arm."""
        if self.source is None:
            raise ConfigurationError("this RobotModel was built from a pin.Model: no source")
        return {
            "kind": self.source.kind,
            "value": self.source.value,
            "package_dirs": list(self.source.package_dirs),
            "frame": self.frame,
            "task": self.task,
            "gravity": self.gravity.tolist(),
            "locked_joints": list(self.locked_joints),
            "locked_configuration": self.locked_configuration.tolist(),
            "tool_offset": self.tool_offset.tolist(),
        }

    @classmethod
    def from_spec(cls, spec: dict[str, Any]) -> RobotModel:
        """Rebuild an arm from [`spec`][hybridnn.model.robot.RobotModel.spec].

        Raises:
            RobotLoadError: if its source is gone or of an unknown kind.
        """
        loaded = load_urdf(spec["kind"], spec["value"], spec.get("package_dirs", ()))
        return cls.from_loaded(
            loaded,
            spec["frame"],
            spec["task"],
            gravity=spec["gravity"],
            locked_joints=spec.get("locked_joints", ()),
            locked_configuration=spec.get("locked_configuration"),
            tool_offset=spec.get("tool_offset"),
        )

    def urdf_text(self) -> str:
        """The URDF text this arm was built from."""
        if self.source is None:
            raise ConfigurationError("this RobotModel was built from a pin.Model: no URDF")
        return self.source.urdf_text()

    def with_urdf(self, xml: str) -> RobotModel:
        """The same frame, task, gravity and locked joints on another URDF text."""
        dirs = self.source.package_dirs if self.source else ()
        return RobotModel.from_urdf_string(
            xml,
            self.frame,
            self.task,
            package_dirs=dirs,
            gravity=self.gravity,
            locked_joints=self.locked_joints,
            locked_configuration=self.locked_configuration,
            tool_offset=self.tool_offset,
        )

    def with_tool_offset(self, offset: npt.ArrayLike) -> RobotModel:
        """The same arm (from its source) with its tool point at ``offset`` in its frame's axes."""
        return RobotModel.from_spec({**self.spec(), "tool_offset": list(np.ravel(offset))})

    def copy(
        self, armature: npt.ArrayLike | None = None, payload: tuple[int, pin.Inertia] | None = None
    ) -> RobotModel:
        """This arm, own ``pin.Data``; ``armature``: rotor inertias; ``payload``: a body added."""
        new = object.__new__(RobotModel)
        new.__dict__.update(self.__dict__)
        if armature is not None or payload is not None:
            new.model, new._model_no_g = self.model.copy(), self._model_no_g.copy()
        if armature is not None:  # M + diag(armature) in CRBA, ABA and RNEA
            new.model.armature = new._model_no_g.armature = vector(armature, self.nv, "armature")
        joint, body = payload if payload is not None else (0, None)
        for model in (new.model, new._model_no_g) if body is not None else ():
            model.inertias[joint] = model.inertias[joint] + body
        new.data, new._data_no_g = new.model.createData(), new._model_no_g.createData()
        new.reference_configuration = self.reference_configuration.copy()
        return new

    # ------------------------------------------------------------------ queries
    @property
    def gravity(self) -> np.ndarray:
        """Gravity vector [m/s^2]."""
        return np.array(self.model.gravity.linear)

    def effort_bounds(self) -> np.ndarray | None:
        """The URDF's effort limits [N m] (``inf`` where none); None if no joint has one."""
        e = np.where(self.effort_limits > 0, self.effort_limits, np.inf)
        return e if np.any(np.isfinite(e)) else None

    @property
    def joint_names(self) -> list[str]:
        """Names of the (unlocked) joints."""
        return list(self.model.names)[1:]

    @functools.cached_property
    def joints(self) -> JointTable:
        """The joints, one row each: kind, place in ``q`` and ``v``, URDF limits.

        Per joint, not per entry of ``q``: a continuous joint's angle and its missing range
        ([`JointTable`][hybridnn.model.joints.JointTable]), where `lower_limits` is
        Pinocchio's per entry of ``q`` (``-1.01 .. 1.01`` on a continuous joint's cosine).

        Raises:
            ConfigurationError: for a joint of several degrees of freedom.
        """
        return JointTable.from_model(self.model)

    @property
    def lower_limits(self) -> np.ndarray:
        """Pinocchio's position lower limits per entry of ``q`` [rad or m] (see `joints`)."""
        return np.array(self.model.lowerPositionLimit)

    @property
    def upper_limits(self) -> np.ndarray:
        """Pinocchio's position upper limits per entry of ``q`` [rad or m] (see `joints`)."""
        return np.array(self.model.upperPositionLimit)

    @property
    def effort_limits(self) -> np.ndarray:
        """Joint effort limits from the URDF [N m or N]."""
        return np.array(self.model.effortLimit)

    def reduce_configuration(self, q_full: npt.ArrayLike) -> np.ndarray:
        """The entries of a full-model configuration that belong to the unlocked joints."""
        return reduce_configuration(self.full_model, self.model, q_full)

    def neutral(self) -> np.ndarray:
        """The neutral configuration."""
        return pin.neutral(self.model)

    def check_state(self, q: npt.ArrayLike, v: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(q, v)`` as arrays of the right shapes.

        Raises:
            ShapeError: for a wrong shape or a non-finite entry.
        """
        return vector(q, self.nq, "q"), vector(v, self.nv, "v")

    def terms(self, q: npt.ArrayLike, v: npt.ArrayLike, *, check: bool = True) -> RobotTerms:
        """M, C, G, J, J' and the tool pose at ``(q, q')``, each computed once.

        Args:
            q: Configuration ``(nq,)``.
            v: Joint velocity ``(nv,)``.
            check: Check the shapes (``False`` for arrays already checked, in inner loops).

        Raises:
            ShapeError: for a wrong shape of ``q`` or ``v``.
        """
        if check:
            q, v = self.check_state(q, v)
        q, v = np.asarray(q), np.asarray(v)
        J, Jdot, position, rotation = self.task_kinematics(q, v)
        model, data = self.model, self.data
        M = pin.crba(model, data, q).copy()
        M[self._lower] = M.T[self._lower]  # crba fills the upper triangle only
        C = pin.computeCoriolisMatrix(model, data, q, v).copy()
        G = pin.computeGeneralizedGravity(model, data, q).copy()
        x = position[:2].copy() if self.task == "planar" else position
        return RobotTerms(q, v, M, C, G, J, Jdot, position, rotation, x)

    def h(
        self,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        w: npt.ArrayLike,
        a: npt.ArrayLike,
        *,
        check: bool = True,
    ) -> np.ndarray:
        """``M(q) a + C(q, v) w + G(q)`` by two RNEA passes, no matrix formed.

        With ``w = qr'`` and ``a = qr''`` it is the robot function of Eq. (27).

        Pinocchio's ``C`` is the Christoffel one, so ``C(q, v) w`` is a symmetric bilinear
        form ``Gamma(v, w)`` and ``Gamma(v, w) = Gamma(s) - Gamma(d)`` with
        ``s = (v + w) / 2``, ``d = (v - w) / 2`` (polarization). RNEA gives
        ``rnea(q, s, a) = M a + Gamma(s) + G`` and, without gravity, ``Gamma(d)``.

        Args:
            q: Configuration ``(nq,)``.
            v: Joint velocity ``(nv,)``.
            w: The velocity ``C`` multiplies ``(nv,)`` (``qr'``).
            a: The acceleration ``M`` multiplies ``(nv,)`` (``qr''``).
            check: Check the shapes (``False`` for arrays already checked, in inner loops).

        Raises:
            ShapeError: for a wrong shape of an argument.
        """
        if check:
            q, v = self.check_state(q, v)
            w, a = vector(w, self.nv, "w"), vector(a, self.nv, "a")
        s, d = polarization(np.asarray(v, dtype=float), np.asarray(w, dtype=float))
        # Two Pinocchio data: the first result is not overwritten by the second call.
        return pin.rnea(self.model, self.data, q, s, a) - pin.rnea(
            self._model_no_g, self._data_no_g, q, d, self._zero_v
        )

    def task_kinematics(
        self, q: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(J, J', position, rotation)`` at a state, no checks: one kinematic pass."""
        model, data, fid = self.model, self.data, self.frame_id
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        H = pin.updateFramePlacement(model, data, fid).homogeneous  # a new array: one copy
        rows, c = self._rows, np.ascontiguousarray  # the kernels take C-ordered arrays
        J = c(pin.getFrameJacobian(model, data, fid, self._ref)[rows])
        Jdot = c(pin.getFrameJacobianTimeVariation(model, data, fid, self._ref)[rows])
        return J, Jdot, H[:3, 3], H[:3, :3]

    def kinematics(self, q: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tool position ``(3,)``, rotation ``(3, 3)`` and task Jacobian ``(m, nv)`` at ``q``."""
        J6 = pin.computeFrameJacobian(
            self.model, self.data, vector(q, self.nq, "q"), self.frame_id, self._ref
        )
        oMf = self.data.oMf[self.frame_id]
        return oMf.translation.copy(), oMf.rotation.copy(), J6[self._rows].copy()

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations ``q''`` for torques ``tau`` (Pinocchio's ABA), no checks."""
        return pin.aba(self.model, self.data, q, v, tau).copy()

    def integrate(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``q (+) dq`` on the configuration manifold (plain sum for revolute joints)."""
        return pin.integrate(self.model, q, dq)

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """The tangent vector from ``q0`` to ``q1``."""
        return pin.difference(self.model, q0, q1)

    def __repr__(self) -> str:
        src = f"{self.source.kind}:{Path(self.source.value).name}" if self.source else "pin.Model"
        if self.source and self.source.kind == "xml":
            src = "xml"
        return (
            f"RobotModel({src}, frame={self.frame!r}, task={self.task!r}, "
            f"nq={self.nq}, nv={self.nv}, m={self.m})"
        )


__all__ = ["RobotModel"]
