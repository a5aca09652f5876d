"""A desired path given in a surface's own coordinates, mapped onto it.

Latitude and longitude on a sphere, angle and height on a cylinder, ``x, y`` on a height
map ([`CurvedSurface.chart`][hybridnn.model.curved.CurvedSurface.chart]): the
coordinates move as ``u(t) = u0 + w s(t)``, ``s`` a ramped start (at rest, reaching rate
one with the time constant ``ramp``), and the path is ``xd = p(u)`` with

    xd' = P u',    xd'' = P u'' + sum_ij p_ij u_i' u_j'

(``P = dp/du``, ``p_ij`` its second derivatives): on the surface at every instant, its
velocity tangent to it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from hybridnn._checks import positive, vector
from hybridnn.control.references import Reference
from hybridnn.control.speed_profiles import ramped
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.rotations import rotation_matrix


class SurfacePath:
    """``xd(t) = p(u0 + w s(t))`` on ``surface``.

    Args:
        surface: A surface with coordinates of its own (a ``chart``).
        start: ``u0`` (2,).
        rate: ``w`` (2,): the coordinates' rates once started [per s].
        ramp: Time constant of the start [s].
    """

    def __init__(
        self, surface: Any, start: npt.ArrayLike, rate: npt.ArrayLike, ramp: float = 0.2
    ) -> None:
        """Store the path; the surface's chart is checked at the start."""
        self.surface = surface
        self.start = vector(start, 2, "start")
        self.rate = vector(rate, 2, "rate")
        self.ramp = positive(ramp, "ramp", allow_zero=True)
        surface.chart(self.start)  # a surface without a chart says so now

    def point(self, t: float) -> np.ndarray:
        """``xd(t)`` alone."""
        return np.asarray(
            self.surface.surface_point(self.start + ramped(t, 1.0, self.ramp)[0] * self.rate)
        )

    def __call__(self, t: float) -> Reference:
        """Value, rate and acceleration at time ``t`` [s]."""
        s, ds, dds = ramped(t, 1.0, self.ramp)
        u, du, ddu = self.start + s * self.rate, ds * self.rate, dds * self.rate
        p, P, P2 = self.surface.chart(u)
        return Reference(p, P @ du, P @ ddu + np.einsum("kij,i,j->k", P2, du, du))


def _aligning(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit ``a`` onto unit ``b`` (Rodrigues, ``a . b > -1``)."""
    w = np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
    c = float(a @ b)
    W = np.array([[c, -w[2], w[1]], [w[2], c, -w[0]], [-w[1], w[0], c]])
    return W + (w[:, None] * w) / (1.0 + c)  # c I + [w]x + w w^T / (1 + c)


class NormalOrientation:
    """A pose task's desired rotation that keeps the tool along the normal at the path.

    ``Rd(t) = A(n0, n(xd(t))) Rd0``: the start's rotation turned by the smallest rotation
    taking the start's normal ``n0`` onto the normal under the desired point, so the tool
    axis along ``n0`` at the start (``[robot] tool_axis``, z by default) stays along the
    normal. Its angular velocity and
    acceleration (world axes) are central differences over ``step`` seconds.

    Args:
        surface: The curved surface.
        path: The desired path on it.
        start: ``Rd0`` ``(3, 3)``, its tool axis along the normal at the path's start.
        max_rate: The largest angular speed the path may ask of the tool [rad/s].
        horizon: How far along the path that is checked [s].
        step: The differences' step [s].

    Raises:
        ConfigurationError: for a path that turns the tool faster than ``max_rate``.
    """

    def __init__(
        self,
        surface: Any,
        path: Any,
        start: npt.ArrayLike,
        *,
        max_rate: float = 2.0,
        horizon: float = 10.0,
        step: float = 1e-4,
    ) -> None:
        """Store the path; check its rotation rate along ``horizon``."""
        self.surface, self.path, self.step = surface, path, positive(step, "step")
        self.start = np.asarray(start, dtype=float).reshape(3, 3)
        self.n0 = self._normal(0.0)
        self.max_rate = positive(max_rate, "max_rate")
        for t in np.linspace(0.0, horizon, 201):
            rate = float(np.linalg.norm(self(t)[1]))
            if rate > self.max_rate:
                raise ConfigurationError(
                    f"the path turns the tool along the normal at {rate:.3g} rad/s at t = "
                    f"{t:.3g} s, above the {self.max_rate:g} rad/s allowed: slow the path or "
                    "follow a flatter part of the surface",
                    param="max_rate",
                )

    def _normal(self, t: float) -> np.ndarray:
        point = getattr(self.path, "point", None)  # a path on the surface: its point alone
        # (a Hold's ``point`` is the held point itself, not a function of time)
        x = point(t) if callable(point) else np.asarray(self.path(t).value, dtype=float)
        return np.asarray(self.surface.normal_at(x))

    def rotation(self, t: float) -> np.ndarray:
        """``Rd(t)``."""
        return _aligning(self.n0, self._normal(t)) @ self.start

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Rd, omega_d, alpha_d)`` at ``t`` [s] (before the start: the start's, at rest).

        ``omega_d`` and ``alpha_d`` from ``Rd`` at ``t - h``, ``t``, ``t + h``: the mean of
        the two steps' rotation vectors over ``h``, and their difference over ``h^2``.
        """
        h = self.step
        t = max(t, h)  # the path is at rest at 0: so is its rotation
        before, now, after = self.rotation(t - h), self.rotation(t), self.rotation(t + h)
        first, second = pin.log3(now @ before.T), pin.log3(after @ now.T)
        return now, (first + second) / (2.0 * h), (second - first) / (h * h)


def desired_orientation(
    orientation: Any, task: str
) -> tuple[np.ndarray | None, Callable[[float], Any] | None]:
    """A pose task's desired rotation at the start, and the one that moves if given.

    ``orientation``: a rotation, or ``t -> (Rd, omega_d, alpha_d)`` (a
    [`NormalOrientation`][hybridnn.control.surface_path.NormalOrientation]).
    """
    moving = orientation if callable(orientation) else None
    start = orientation(0.0)[0] if moving is not None else orientation
    if task != "pose":
        return None, None
    return rotation_matrix(start, "a pose task's desired orientation"), moving
