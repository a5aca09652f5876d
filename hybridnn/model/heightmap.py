"""A height map ``z = h(x, y)`` from a grid, the tool above it pressing down.

The grid is interpolated by a bicubic spline (SciPy's ``RectBivariateSpline``), so the
normal and its rate are continuous. The penetration is the exact distance to the surface:
the foot point ``u* = (x, y)`` of the tool point ``x`` minimises ``|x - p(u)|^2`` with
``p(u) = (u, h(u))``, found by Newton's method on

    G(u) = (x - p(u)) . p_i(u) = 0,    dG/du = -A,    A_ij = p_i . p_j - (x - p) . p_ij

Then ``d = (x - p(u*)) . N``, ``n(x) = N(u*)`` with ``N = -nu / |nu|``,
``nu = p_1 x p_2 = (-h_x, -h_y, 1)`` (the tool pushes down), and the normal's Jacobian is
``dN/du A^-1 P^T`` (``P = [p_1 p_2]``, ``du*/dx = A^-1 P^T`` from ``G = 0``) with
``dN/du_j = -(I - N N^T) nu_j / |nu|``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.interpolate import RectBivariateSpline

from hybridnn._checks import positive, vector
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.curved import CurvedSurface

#: Newton steps on the foot point at most (it converges in 2-3 near the surface).
_FOOT_STEPS = 8


class HeightMap(CurvedSurface):
    """``z = h(x, y)`` on a grid: ``heights[i, j]`` at ``(x0 + i cell, y0 + j cell)``.

    Args:
        heights: The grid ``(nx, ny)`` [m], at least 4 x 4 (a bicubic spline).
        cell: The grid's spacing [m].
        origin: ``(x0, y0)``, where ``heights[0, 0]`` is [m].
        stiffness: ``k`` [N/m].
        anchor: Where its tangent plane is taken (default: the grid's centre).

    Raises:
        ConfigurationError: for a grid smaller than 4 x 4 or with non-finite heights.
    """

    def __init__(
        self,
        heights: npt.ArrayLike,
        cell: float,
        origin: npt.ArrayLike = (0.0, 0.0),
        stiffness: float = 1e4,
        anchor: npt.ArrayLike | None = None,
    ) -> None:
        """Fit the spline; check the grid."""
        h = np.asarray(heights, dtype=float)
        if h.ndim != 2 or min(h.shape) < 4 or not np.all(np.isfinite(h)):
            raise ConfigurationError(
                f"heights must be a finite grid of at least 4 x 4, got shape {h.shape}",
                param="heights",
            )
        self.heights = h
        self.cell = positive(cell, "cell")
        self.origin = vector(origin, 2, "origin")
        self.stiffness = positive(stiffness, "stiffness")
        xs = self.origin[0] + self.cell * np.arange(h.shape[0])
        ys = self.origin[1] + self.cell * np.arange(h.shape[1])
        spline = RectBivariateSpline(xs, ys, h, kx=3, ky=3, s=0)
        # Within a grid cell the spline is one bicubic (its knots are grid points): its
        # coefficients C[i, j] (powers of the offsets from the cell's corner) from its
        # values on a 4 x 4 grid in the cell, V C V^T = values (V the Vandermonde matrix).
        o = self.cell * np.array([0.0, 0.25, 0.5, 0.75])
        X, Y = (xs[:-1, None] + o).ravel(), (ys[:-1, None] + o).ravel()
        values = spline(X, Y).reshape(h.shape[0] - 1, 4, h.shape[1] - 1, 4)
        V_inv = np.linalg.inv(np.vander(o, 4, increasing=True))
        self._coeffs = np.einsum("pa,iajb,qb->ijpq", V_inv, values, V_inv)
        self._cells = self._coeffs.tolist()  # the same, as floats for the per-step arithmetic
        self.spline = spline
        centre = np.array([xs.mean(), ys.mean(), 0.0])
        centre[2] = self._h(centre[:2])[0]
        self.anchor = centre if anchor is None else self.project(vector(anchor, 3, "anchor"))

    @property
    def extent(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The grid's ``(x_min, x_max), (y_min, y_max)`` [m]: where its heights are known."""
        nx, ny = self.heights.shape
        x0, y0 = float(self.origin[0]), float(self.origin[1])
        return (x0, x0 + (nx - 1) * self.cell), (y0, y0 + (ny - 1) * self.cell)

    def off_domain(self, x: np.ndarray) -> str:
        """Why ``x`` is not over the grid, or ``""``.

        Past the grid's edge the spline's heights are an extrapolation of the edge cells,
        not the map's.
        """
        (x_lo, x_hi), (y_lo, y_hi) = self.extent
        slack = 1e-9 * self.cell
        if x_lo - slack <= x[0] <= x_hi + slack and y_lo - slack <= x[1] <= y_hi + slack:
            return ""
        return (
            f"off the height map's grid (x {x_lo:.4g} .. {x_hi:.4g} m, "
            f"y {y_lo:.4g} .. {y_hi:.4g} m)"
        )

    @classmethod
    def from_file(
        cls, path: str | Path, cell: float, scale: float = 1.0, **kwargs: Any
    ) -> HeightMap:
        """A grid from a ``.npy`` array [m], or an image's grey levels times ``scale`` [m].

        Raises:
            ConfigurationError: for a file that is not there or not a grid.
        """
        p = Path(path)
        if not p.is_file():
            raise ConfigurationError(f"height map {str(p)!r} not found", param="heights")
        if p.suffix == ".npy":
            grid = np.load(p)
        else:
            import matplotlib.image as mpimg

            image = np.asarray(mpimg.imread(p), dtype=float)
            grid = image[..., :3].mean(axis=-1) if image.ndim == 3 else image
        return cls(scale * np.asarray(grid, dtype=float), cell, **kwargs)

    def _h(self, u: np.ndarray) -> np.ndarray:
        """``h, h_x, h_y, h_xx, h_xy, h_yy`` at ``u``: its cell's bicubic.

        Past the grid's edge, the edge cell's (as the spline extrapolates).
        """
        return np.array(self._derivatives(float(u[0]), float(u[1])))

    def _derivatives(self, x: float, y: float) -> tuple[float, ...]:
        """``_h`` in floats: the cell's ``C[a][b]`` against powers of the offsets."""
        fx, fy = (x - self.origin[0]) / self.cell, (y - self.origin[1]) / self.cell
        i = min(max(int(math.floor(fx)), 0), self._coeffs.shape[0] - 1)
        j = min(max(int(math.floor(fy)), 0), self._coeffs.shape[1] - 1)
        dx, dy = (fx - i) * self.cell, (fy - j) * self.cell
        C = self._cells[i][j]
        # c_a(y) = sum_b C[a][b] dy^b and its first two y-derivatives, per power a of dx
        c = [r[0] + dy * (r[1] + dy * (r[2] + dy * r[3])) for r in C]
        cy = [r[1] + dy * (2 * r[2] + 3 * dy * r[3]) for r in C]
        cyy = [2 * r[2] + 6 * dy * r[3] for r in C]

        def along_x(v: list[float]) -> tuple[float, float, float]:
            return (
                v[0] + dx * (v[1] + dx * (v[2] + dx * v[3])),
                v[1] + dx * (2 * v[2] + 3 * dx * v[3]),
                2 * v[2] + 6 * dx * v[3],
            )

        h, hx, hxx = along_x(c)
        hy, hxy, _ = along_x(cy)
        return h, hx, hy, hxx, hxy, along_x(cyy)[0]

    def surface_point(self, u: np.ndarray) -> np.ndarray:
        """``(x, y, h(x, y))``."""
        return np.array([u[0], u[1], self._derivatives(float(u[0]), float(u[1]))[0]])

    def chart(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, y) -> (x, y, h)`` and its rates."""
        h, hx, hy, hxx, hxy, hyy = self._h(np.asarray(u, dtype=float))
        d1 = np.array([[1.0, 0.0], [0.0, 1.0], [hx, hy]])
        d2 = np.zeros((3, 2, 2))
        d2[2] = [[hxx, hxy], [hxy, hyy]]
        return np.array([u[0], u[1], h]), d1, d2

    def _foot(self, x: np.ndarray) -> tuple[float, ...]:
        """Newton on the foot point: the height's derivatives there, ``w``, and ``A``."""
        ux, uy = float(x[0]), float(x[1])
        for step in range(_FOOT_STEPS + 1):
            h, hx, hy, hxx, hxy, hyy = self._derivatives(ux, uy)
            wx, wy, wz = x[0] - ux, x[1] - uy, x[2] - h
            a11, a12, a22 = 1 + hx * hx - wz * hxx, hx * hy - wz * hxy, 1 + hy * hy - wz * hyy
            det = a11 * a22 - a12 * a12
            b1, b2 = wx + hx * wz, wy + hy * wz  # P^T w
            if step == _FOOT_STEPS or b1 * b1 + b2 * b2 < 1e-24:
                break
            ux, uy = ux + (a22 * b1 - a12 * b2) / det, uy + (a11 * b2 - a12 * b1) / det
        return hx, hy, hxx, hxy, hyy, wx, wy, wz, a11, a12, a22, det

    def normal_at(self, x: np.ndarray) -> np.ndarray:
        """The normal at the foot point alone."""
        hx, hy = self._foot(x)[:2]
        return np.array([hx, hy, -1.0]) / math.sqrt(1.0 + hx * hx + hy * hy)

    def geometry(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """``(d, n, H)`` at the foot point (the module's formulas, written for this chart).

        With ``p = (u, h(u))``: ``P^T P = I + g g^T`` (``g = (h_x, h_y)``), ``p_ij`` is
        ``(0, 0, h_ij)``, so ``A = I + g g^T - w_z Hh`` (``Hh`` the height's Hessian) and
        ``nu = (-h_x, -h_y, 1)``, ``nu_j = (-h_xj, -h_yj, 0)``.
        """
        hx, hy, hxx, hxy, hyy, wx, wy, wz, a11, a12, a22, det = self._foot(x)
        length = math.sqrt(1.0 + hx * hx + hy * hy)
        N = np.array([hx, hy, -1.0]) / length  # -nu / |nu|: the tool pushes down
        dnu = np.array([[-hxx, -hxy], [-hxy, -hyy], [0.0, 0.0]])
        dN = -(np.eye(3) - np.outer(N, N)) @ dnu / length
        A_inv = np.array([[a22, -a12], [-a12, a11]]) / det
        Pt = np.array([[1.0, 0.0, hx], [0.0, 1.0, hy]])
        d = float(wx * N[0] + wy * N[1] + wz * N[2])
        return d, N, dN @ (A_inv @ Pt)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description (the grid included)."""
        return {
            "type": "heightmap",
            "heights": self.heights.tolist(),
            "cell": self.cell,
            "origin": self.origin.tolist(),
            **super().to_dict(),
        }
