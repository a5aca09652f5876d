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

from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnn._checks import positive, vector
from hybridnn.control.references import Reference, ramped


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

    def __call__(self, t: float) -> Reference:
        """Value, rate and acceleration at time ``t`` [s]."""
        s, ds, dds = ramped(t, 1.0, self.ramp)
        u, du, ddu = self.start + s * self.rate, ds * self.rate, dds * self.rate
        p, P, P2 = self.surface.chart(u)
        return Reference(p, P @ du, P @ ddu + np.einsum("kij,i,j->k", P2, du, du))
