"""The paper's two-link arm in closed form (Sec. 5), an independent check of Pinocchio.

Point masses at the link tips, revolute joints about z, ``q1`` from the x axis,
gravity ``g0`` along -y. The paper prints ``m2 l2 g C2`` as the second term of
``G1``; the Lagrangian of this arm gives ``m2 l2 g0 C12``, used here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hybridnn._checks import positive, vector
from hybridnn.model.arms import PAPER_GRAVITY, PAPER_LENGTHS, PAPER_MASSES
from hybridnn.model.terms import RobotTerms


@dataclass(frozen=True)
class TwoLinkClosedForm:
    """Closed-form ``M, C, G, J, J', x`` of the two-link arm.

    Attributes:
        m1: Mass at the tip of link 1 [kg].
        m2: Mass at the tip of link 2 [kg].
        l1: Length of link 1 [m].
        l2: Length of link 2 [m].
        g0: Gravity [m/s^2], along -y.
    """

    m1: float = PAPER_MASSES[0]
    m2: float = PAPER_MASSES[1]
    l1: float = PAPER_LENGTHS[0]
    l2: float = PAPER_LENGTHS[1]
    g0: float = PAPER_GRAVITY

    def __post_init__(self) -> None:
        for name in ("m1", "m2", "l1", "l2"):
            positive(getattr(self, name), name)
        positive(self.g0, "g0", allow_zero=True)

    def M(self, q: npt.ArrayLike) -> np.ndarray:
        """Inertia matrix [kg m^2]."""
        q = vector(q, 2, "q")
        m1, m2, l1, l2 = self.m1, self.m2, self.l1, self.l2
        c2 = np.cos(q[1])
        m11 = l2**2 * m2 + l1**2 * (m1 + m2) + 2 * l1 * l2 * m2 * c2
        m12 = l2**2 * m2 + l1 * l2 * m2 * c2
        return np.array([[m11, m12], [m12, l2**2 * m2]])

    def C(self, q: npt.ArrayLike, v: npt.ArrayLike) -> np.ndarray:
        """Coriolis matrix ``V_m`` [kg m^2/s]."""
        q, v = vector(q, 2, "q"), vector(v, 2, "v")
        k = self.l1 * self.l2 * self.m2 * np.sin(q[1])
        return np.array([[-k * v[1], -k * (v[0] + v[1])], [k * v[0], 0.0]])

    def G(self, q: npt.ArrayLike) -> np.ndarray:
        """Gravity torques [N m] (with the ``C12`` term of ``G1``)."""
        q = vector(q, 2, "q")
        c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
        g2 = self.m2 * self.l2 * self.g0 * c12
        return np.array([(self.m1 + self.m2) * self.l1 * self.g0 * c1 + g2, g2])

    def x(self, q: npt.ArrayLike) -> np.ndarray:
        """Tip position (x1, x2) [m]."""
        q = vector(q, 2, "q")
        a, b = q[0], q[0] + q[1]
        return np.array(
            [self.l1 * np.cos(a) + self.l2 * np.cos(b), self.l1 * np.sin(a) + self.l2 * np.sin(b)]
        )

    def J(self, q: npt.ArrayLike) -> np.ndarray:
        """Planar Jacobian ``dx/dq`` [m/rad]."""
        q = vector(q, 2, "q")
        a, b = q[0], q[0] + q[1]
        s1, c1, s12, c12 = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
        return np.array(
            [
                [-self.l1 * s1 - self.l2 * s12, -self.l2 * s12],
                [self.l1 * c1 + self.l2 * c12, self.l2 * c12],
            ]
        )

    def Jdot(self, q: npt.ArrayLike, v: npt.ArrayLike) -> np.ndarray:
        """Time derivative of the planar Jacobian [m/(rad s)]."""
        q, v = vector(q, 2, "q"), vector(v, 2, "v")
        a, b = q[0], q[0] + q[1]
        w1, w12 = v[0], v[0] + v[1]
        s1, c1, s12, c12 = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
        return np.array(
            [
                [-self.l1 * c1 * w1 - self.l2 * c12 * w12, -self.l2 * c12 * w12],
                [-self.l1 * s1 * w1 - self.l2 * s12 * w12, -self.l2 * s12 * w12],
            ]
        )

    def terms(self, q: npt.ArrayLike, v: npt.ArrayLike) -> RobotTerms:
        """The same [`RobotTerms`][] a [`RobotModel`][hybridnn.model.robot.RobotModel] gives."""
        q, v = vector(q, 2, "q"), vector(v, 2, "v")
        x = self.x(q)
        ang = q[0] + q[1]
        rot = np.array(
            [[np.cos(ang), -np.sin(ang), 0.0], [np.sin(ang), np.cos(ang), 0.0], [0.0, 0.0, 1.0]]
        )
        return RobotTerms(
            q=q,
            v=v,
            M=self.M(q),
            C=self.C(q, v),
            G=self.G(q),
            J=self.J(q),
            Jdot=self.Jdot(q, v),
            position=np.r_[x, 0.0],
            rotation=rot,
            x=x,
        )
