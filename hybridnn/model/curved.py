"""Curved compliant surfaces: a sphere, a cylinder, an implicit surface ``phi(x) = 0``.

Each is compliant along its local normal: the tool at ``x`` penetrates by the signed
distance ``d(x)`` (positive inside, the side the tool pushes into) and the surface answers
``F = k max(d(x), 0)`` along ``n(x) = grad d``, the direction the tool pushes. The paper's
``K`` (Eq. 5-6) becomes ``K(x) = k n(x)^T``: exact for a distance function, since
``F' = k grad d . x' = K(x) x'``. The law needs the normal's rate as well,
``n' = H(x) x'`` with ``H = grad grad d`` ([`CurvedSurface.geometry`][] gives all three).

For a sphere of centre ``c``, radius ``rho``, the tool outside (``u = (x - c) / |x - c|``):

    d = rho - |x - c|,   n = -u,   H = -(I - u u^T) / |x - c|

(the signs flip for a tool inside it); for a cylinder, the same with ``x - c`` replaced by
its part across the axis ``e`` and ``I`` by ``I - e e^T``. An implicit surface gives
``phi`` (positive inside) and its gradient: ``d = phi / |grad phi|`` (the distance to first
order, exact where ``|grad phi| = 1``), ``n = grad phi / |grad phi|`` and
``H = (I - n n^T) grad grad phi / |grad phi|``.

Where the library needs one plane (the start configuration, the approach from free space,
the sensor's axes), a curved surface is its tangent plane at its ``anchor``
([`CurvedSurface.tangent`][]); the controller and the plants take the tangent plane at the
tool at every step ([`CurvedSurface.local`][]).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnn._checks import positive, vector
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.surface import PlaneSurface

#: Which side of a closed surface the tool is on: it presses in from outside, or out from inside.
SIDES = ("outside", "inside")

#: Closer to the axis or the centre than this, the normal is not defined [m].
_MIN_RADIUS = 1e-9
_EYE = np.eye(3)


class CurvedSurface(ABC):
    """A compliant surface whose normal depends on where the tool is (``p = 1``).

    A subclass implements [`geometry`][hybridnn.model.curved.CurvedSurface.geometry] and,
    for paths in its own coordinates, [`chart`][hybridnn.model.curved.CurvedSurface.chart].

    Attributes:
        stiffness: ``k`` [N/m].
        anchor: A point the surface's tangent plane is taken at where one plane is needed.
        p: Force directions (1).
    """

    stiffness: float
    anchor: np.ndarray
    p: int = 1

    @abstractmethod
    def geometry(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """``(d, n, H)`` at ``x`` (3,): the penetration [m], the unit normal, its Jacobian."""

    def chart(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The surface point at coordinates ``u`` (2,), its ``(3, 2)`` and ``(3, 2, 2)`` rates.

        Raises:
            ConfigurationError: for a surface without coordinates of its own.
        """
        raise ConfigurationError(
            f"a {type(self).__name__} has no coordinates of its own: give its path in x, y, z"
        )

    def surface_point(self, u: np.ndarray) -> np.ndarray:
        """The surface point at coordinates ``u`` (2,) (``chart``'s first value, alone)."""
        return self.chart(u)[0]

    def normal_at(self, x: np.ndarray) -> np.ndarray:
        """The unit normal at ``x`` alone (``geometry``'s second value)."""
        return self.geometry(x)[1]

    def off_domain(self, x: np.ndarray) -> str:
        """Where ``x`` (3,) is beyond the part the surface is known on, or ``""``.

        A sphere and a cylinder are known everywhere; a height map over its grid.
        """
        return ""

    def local(self, x: np.ndarray) -> PlaneSurface:
        """The tangent plane at the surface point nearest ``x``: the contact there."""
        d, n, _ = self.geometry(np.asarray(x, dtype=float))
        return PlaneSurface(x - d * n, n, self.stiffness)

    def tangent(self) -> PlaneSurface:
        """The tangent plane at the anchor."""
        return self.local(self.anchor)

    # The view of one plane (the tangent at the anchor), exact where a point is given.
    def penetration(self, position: np.ndarray) -> float:
        """Signed depth below the surface [m] (negative: free space)."""
        return float(self.geometry(np.asarray(position, dtype=float))[0])

    def project(self, point: np.ndarray) -> np.ndarray:
        """The surface point nearest ``point`` (3,)."""
        d, n, _ = self.geometry(np.asarray(point, dtype=float))
        return point - d * n

    def force(self, position: np.ndarray) -> float:
        """Contact force [N], zero out of contact."""
        return self.stiffness * max(self.penetration(position), 0.0)

    def forces(self, position: np.ndarray) -> np.ndarray:
        """The force as a ``(1,)`` array [N]."""
        return np.array([self.force(position)])

    @property
    def planes(self) -> tuple[PlaneSurface, ...]:
        """The tangent plane at the anchor."""
        return (self.tangent(),)

    @property
    def normals(self) -> np.ndarray:
        """The normal at the anchor ``(1, 3)``."""
        return self.tangent().normals

    def task_normals(self, task: str) -> np.ndarray:
        """The normal at the anchor in task coordinates ``(1, m)``."""
        return self.tangent().task_normals(task)

    def K(self, task: str) -> np.ndarray:
        """``K`` at the anchor ``(1, m)``."""
        return self.tangent().K(task)

    def with_anchor(self, point: npt.ArrayLike) -> CurvedSurface:
        """The same surface anchored at the surface point nearest ``point``."""
        return self._copy(anchor=self.project(vector(point, 3, "anchor")))

    def with_stiffness(self, stiffness: float) -> CurvedSurface:
        """The same surface with another stiffness [N/m] (a controller's estimate of it)."""
        return self._copy(stiffness=positive(stiffness, "stiffness"))

    def _copy(self, **changes: Any) -> CurvedSurface:
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.__dict__.update(changes)
        return new

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description (type and parameters, stiffness, anchor)."""
        return {
            "stiffness": self.stiffness,
            "anchor": self.anchor.tolist(),
            "normal": self.tangent().normal.tolist(),  # at the anchor
        }


def _side(side: str) -> float:
    if side not in SIDES:
        raise ConfigurationError(
            f"side must be one of {', '.join(SIDES)}, got {side!r}", param="side"
        )
    return -1.0 if side == "outside" else 1.0


def _radial(w: np.ndarray, sign: float, across: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """``(r, n, H)`` for the radial vector ``w``: the distance's shared part."""
    r = float(np.sqrt(w @ w))
    if r < _MIN_RADIUS:
        raise ConfigurationError("the tool is on the surface's centre or axis: no normal there")
    u = w / r
    return r, sign * u, sign * (across - u[:, None] * u) / r


class Sphere(CurvedSurface):
    """A compliant sphere.

    Args:
        center: Its centre [m].
        radius: Its radius [m].
        stiffness: ``k`` [N/m].
        side: ``"outside"`` (the tool presses in, a ball) or ``"inside"`` (a bowl).
        anchor: Where its tangent plane is taken (default: its top, or its bottom inside).
    """

    def __init__(
        self,
        center: npt.ArrayLike,
        radius: float,
        stiffness: float,
        side: str = "outside",
        anchor: npt.ArrayLike | None = None,
    ) -> None:
        """Check and store it."""
        self.center = vector(center, 3, "center")
        self.radius = positive(radius, "radius")
        self.stiffness = positive(stiffness, "stiffness")
        self.side = side
        self._sign = _side(side)
        top = self.center + np.array([0.0, 0.0, -self._sign * self.radius])
        self.anchor = top if anchor is None else self.project(vector(anchor, 3, "anchor"))

    def geometry(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """``(d, n, H)`` in closed form (the module's formulas)."""
        r, n, H = _radial(x - self.center, self._sign, _EYE)
        return self._sign * (r - self.radius), n, H

    def surface_point(self, u: np.ndarray) -> np.ndarray:
        """The point at latitude ``u[0]``, longitude ``u[1]``."""
        cl = math.cos(u[0])
        return self.center + self.radius * np.array(
            [cl * math.cos(u[1]), cl * math.sin(u[1]), math.sin(u[0])]
        )

    def chart(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Latitude ``u[0]`` and longitude ``u[1]`` [rad] (z up): the point and its rates."""
        lat, lon = float(u[0]), float(u[1])
        cl, sl, co, so = np.cos(lat), np.sin(lat), np.cos(lon), np.sin(lon)
        rho = self.radius
        p = self.center + rho * np.array([cl * co, cl * so, sl])
        d1 = rho * np.array([[-sl * co, -cl * so], [-sl * so, cl * co], [cl, 0.0]])
        d2 = np.empty((3, 2, 2))
        d2[:, 0, 0] = rho * np.array([-cl * co, -cl * so, -sl])
        d2[:, 0, 1] = d2[:, 1, 0] = rho * np.array([sl * so, -sl * co, 0.0])
        d2[:, 1, 1] = rho * np.array([-cl * co, -cl * so, 0.0])
        return p, d1, d2

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description."""
        return {
            "type": "sphere",
            "center": self.center.tolist(),
            "radius": self.radius,
            "side": self.side,
            **super().to_dict(),
        }


#: A cylinder's angle 0 points along world +z made perpendicular to its axis (the top of a
#: level pipe); for a vertical axis, along world +x.
ANGLE_ZERO = np.array([0.0, 0.0, 1.0])
ANGLE_ZERO_VERTICAL = np.array([1.0, 0.0, 0.0])


def _across(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angle 0 and angle 90 degrees across unit ``axis``: ``b1``, and ``b2 = axis x b1``.

    ``b1`` is [`ANGLE_ZERO`][hybridnn.model.curved.ANGLE_ZERO] made perpendicular to the
    axis, or [`ANGLE_ZERO_VERTICAL`][hybridnn.model.curved.ANGLE_ZERO_VERTICAL] where the
    axis is vertical (their part across the axis shorter than 1e-6); the angle turns
    right-handed about the axis.
    """
    b1 = ANGLE_ZERO - (ANGLE_ZERO @ axis) * axis
    if np.linalg.norm(b1) < 1e-6:
        b1 = ANGLE_ZERO_VERTICAL - (ANGLE_ZERO_VERTICAL @ axis) * axis
    b1 = b1 / np.linalg.norm(b1)
    return b1, np.cross(axis, b1)


class Cylinder(CurvedSurface):
    """A compliant cylinder of infinite length.

    Its chart is angle and height: the point ``c + h e + rho (cos(a) b1 + sin(a) b2)``,
    ``c`` the given axis point, ``e`` the axis, angle ``a = 0`` along ``b1``, world +z made
    perpendicular to the axis (the top of a level pipe, whichever way it lies; world +x
    for a vertical axis), ``b2 = e x b1`` (the angle turns right-handed about the axis).

    Args:
        point: A point of its axis [m].
        axis: The axis' direction (normalised).
        radius: Its radius [m].
        stiffness: ``k`` [N/m].
        side: ``"outside"`` (a pipe's outside) or ``"inside"`` (a bore).
        anchor: Where its tangent plane is taken (default: angle 0, height 0 of its chart:
            the top above ``point``).
    """

    def __init__(
        self,
        point: npt.ArrayLike,
        axis: npt.ArrayLike,
        radius: float,
        stiffness: float,
        side: str = "outside",
        anchor: npt.ArrayLike | None = None,
    ) -> None:
        """Check and store it."""
        self.point = vector(point, 3, "point")
        e = vector(axis, 3, "axis")
        if np.linalg.norm(e) < 1e-12:
            raise ConfigurationError(f"axis must be non-zero, got {axis!r}", param="axis")
        self.axis = e / np.linalg.norm(e)
        self.radius = positive(radius, "radius")
        self.stiffness = positive(stiffness, "stiffness")
        self.side = side
        self._sign = _side(side)
        self._b1, self._b2 = _across(self.axis)
        self._across_axis = np.eye(3) - np.outer(self.axis, self.axis)
        self.anchor = (
            self.chart(np.zeros(2))[0]
            if anchor is None
            else self.project(vector(anchor, 3, "anchor"))
        )

    def geometry(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """``(d, n, H)`` in closed form (the module's formulas, across the axis)."""
        w = self._across_axis @ (x - self.point)
        r, n, H = _radial(w, self._sign, self._across_axis)
        return self._sign * (r - self.radius), n, H

    def surface_point(self, u: np.ndarray) -> np.ndarray:
        """The point at angle ``u[0]``, height ``u[1]``."""
        radial = math.cos(u[0]) * self._b1 + math.sin(u[0]) * self._b2
        return self.point + u[1] * self.axis + self.radius * radial

    def chart(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Angle ``u[0]`` [rad] about the axis (0: the top) and height ``u[1]`` [m] along it."""
        a, h = float(u[0]), float(u[1])
        rho, b1, b2 = self.radius, self._b1, self._b2
        radial = np.cos(a) * b1 + np.sin(a) * b2
        p = self.point + h * self.axis + rho * radial
        d1 = np.column_stack([rho * (-np.sin(a) * b1 + np.cos(a) * b2), self.axis])
        d2 = np.zeros((3, 2, 2))
        d2[:, 0, 0] = -rho * radial
        return p, d1, d2

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description."""
        return {
            "type": "cylinder",
            "point": self.point.tolist(),
            "axis": self.axis.tolist(),
            "radius": self.radius,
            "side": self.side,
            **super().to_dict(),
        }


class ImplicitSurface(CurvedSurface):
    """``phi(x) = 0``, ``phi > 0`` inside (where the tool pushes), given with its gradient.

    Args:
        phi: ``x -> phi(x)``.
        gradient: ``x -> grad phi (3,)``.
        stiffness: ``k`` [N/m].
        anchor: A point near the surface (its tangent plane is taken there).
        hessian: ``x -> grad grad phi (3, 3)``; by central differences of the gradient if
            omitted (step ``1e-6`` m).
    """

    def __init__(
        self,
        phi: Callable[[np.ndarray], float],
        gradient: Callable[[np.ndarray], np.ndarray],
        stiffness: float,
        anchor: npt.ArrayLike,
        hessian: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        """Store it; the anchor is moved onto the surface."""
        self.phi, self.gradient, self.hessian = phi, gradient, hessian
        self.stiffness = positive(stiffness, "stiffness")
        self.anchor = vector(anchor, 3, "anchor")
        for _ in range(20):  # onto the surface (Newton along the normal)
            self.anchor = self.project(self.anchor)

    def _hessian(self, x: np.ndarray) -> np.ndarray:
        if self.hessian is not None:
            return np.asarray(self.hessian(x), dtype=float)
        h, eye = 1e-6, np.eye(3)
        cols = [
            (np.asarray(self.gradient(x + h * e)) - self.gradient(x - h * e)) / (2 * h) for e in eye
        ]
        H = np.column_stack(cols)
        return 0.5 * (H + H.T)

    def geometry(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """``(d, n, H)`` to first order in the distance (the module's formulas)."""
        g = np.asarray(self.gradient(x), dtype=float)
        length = float(np.sqrt(g @ g))
        if not length > 1e-12:
            raise ConfigurationError(f"grad phi vanishes at {x.tolist()}: no normal there")
        n = g / length
        H = (np.eye(3) - np.outer(n, n)) @ self._hessian(x) / length
        return float(self.phi(x)) / length, n, H

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description (the function is not: its name only)."""
        return {
            "type": "implicit",
            "phi": getattr(self.phi, "__name__", "phi"),
            **super().to_dict(),
        }
