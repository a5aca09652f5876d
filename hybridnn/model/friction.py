"""Friction of the contact and of the joints, regularised so a fixed 1 ms step stays stable.

Coulomb friction is discontinuous at zero speed; a plant integrated with a fixed step needs
it smooth. Both models here are regularised with a slip speed ``s``:

- on the surface, the tool drags it with ``f_t = mu F v_t / sqrt(abs(v_t)^2 + s^2)``
  (``v_t`` the tool's speed along the surface, ``F`` the normal force): Coulomb's
  ``mu F`` when sliding faster than ``s``, a stiff viscous drag ``mu F / s`` below;
- in a joint, ``tau_f = b q' + c tanh(q' / s_j)`` (viscous ``b``, Coulomb ``c``), the
  URDF's ``<dynamics damping friction>`` or values of the user's.

Below the slip speed the drag acts like a damper of rate ``mu F / (s m)`` on a tool of
inertia ``m``: [`Friction.slip_rate`][] gives it, for the plant's step to resolve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridnn._checks import positive
from hybridnn._jit import kernel


@dataclass(frozen=True)
class Friction:
    """Coulomb friction on the surface, viscous and Coulomb friction in the joints.

    Attributes:
        mu: Coulomb coefficient of the surface (0: frictionless, the paper); with several
            planes, the largest of ``plane_mu``.
        plane_mu: One coefficient per plane (None: ``mu`` for every plane).
        slip_speed: Regularisation speed of the surface friction [m/s].
        joint_damping: Viscous coefficient per joint [N m s/rad] (None: none).
        joint_coulomb: Coulomb friction torque per joint [N m] (None: none).
        joint_slip_speed: Regularisation speed of the joint friction [rad/s].
    """

    mu: float = 0.0
    slip_speed: float = 1e-3
    plane_mu: tuple[float, ...] | None = None
    joint_damping: tuple[float, ...] | None = None
    joint_coulomb: tuple[float, ...] | None = None
    joint_slip_speed: float = 0.01

    def __post_init__(self) -> None:
        positive(self.mu, "friction", allow_zero=True)
        for i, x in enumerate(self.plane_mu or ()):
            positive(x, f"friction[{i}]", allow_zero=True)
        positive(self.slip_speed, "slip_speed")
        positive(self.joint_slip_speed, "joint_slip_speed")
        for name in ("joint_damping", "joint_coulomb"):
            for i, x in enumerate(getattr(self, name) or ()):
                positive(x, f"{name}[{i}]", allow_zero=True)

    @property
    def has_joint_friction(self) -> bool:
        """Whether any joint has friction."""
        return any(any(x) for x in (self.joint_damping or (), self.joint_coulomb or ()))

    def mu_of(self, plane: int) -> float:
        """The Coulomb coefficient of plane ``plane``."""
        return self.mu if self.plane_mu is None else self.plane_mu[plane]

    def surface_drag(
        self,
        normal_force: float,
        velocity: np.ndarray,
        normal: np.ndarray,
        mu: float | None = None,
    ) -> np.ndarray:
        """The tangential force the tool exerts on the surface ``(3,)`` [N] (along its slip).

        Args:
            normal_force: Compressive normal force [N].
            velocity: The tool point's velocity ``(3,)`` [m/s].
            normal: The surface's unit normal ``(3,)``.
            mu: This plane's coefficient (default: ``mu``).
        """
        mu = self.mu if mu is None else mu
        return coulomb_drag(
            mu,
            float(normal_force),
            np.ascontiguousarray(velocity, dtype=float),
            np.ascontiguousarray(normal, dtype=float),
            self.slip_speed,
        )

    def joint_torque(self, v: np.ndarray) -> np.ndarray:
        """The friction torque the joints resist with ``(nv,)`` [N m] (opposes ``q'``)."""
        none = np.zeros(0)
        return joint_friction(
            np.ascontiguousarray(v, dtype=float),
            none if self.joint_damping is None else np.asarray(self.joint_damping, dtype=float),
            none if self.joint_coulomb is None else np.asarray(self.joint_coulomb, dtype=float),
            self.joint_slip_speed,
        )

    def slip_rate(self, normal_force: float, mass: float) -> float:
        """The decay rate of a slip below the slip speed [1/s]: ``mu F / (s m)``."""
        return self.mu * normal_force / (self.slip_speed * mass)


#: No friction anywhere (the paper's plant).
NO_FRICTION = Friction()


@kernel
def coulomb_drag(
    mu: float, normal_force: float, velocity: np.ndarray, normal: np.ndarray, slip_speed: float
) -> np.ndarray:
    """``mu F v_t / sqrt(|v_t|^2 + s^2)`` ``(3,)``, ``v_t`` the velocity along the surface.

    Zero for ``mu = 0`` or no contact (``F <= 0``).
    """
    if mu == 0.0 or normal_force <= 0.0:
        return np.zeros(3)
    slip = velocity - (normal @ velocity) * normal
    return (mu * normal_force / math.sqrt(slip @ slip + slip_speed**2)) * slip


@kernel
def joint_friction(
    v: np.ndarray, damping: np.ndarray, coulomb: np.ndarray, slip_speed: float
) -> np.ndarray:
    """``b q' + c tanh(q' / s)`` per joint; an empty ``b`` or ``c`` is none."""
    tau = np.zeros(v.size)
    if damping.size > 0:
        tau += damping * v
    if coulomb.size > 0:
        tau += coulomb * np.tanh(v / slip_speed)
    return tau
