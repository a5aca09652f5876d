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

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.interpolate import RectBivariateSpline

from hybridnn._checks import positive, vector
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.curved import CurvedSurface

#: Newton steps on the foot point (it converges in 2-3 near the surface).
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
        self._spline = RectBivariateSpline(xs, ys, h, kx=3, ky=3, s=0)
        centre = np.array([xs.mean(), ys.mean(), 0.0])
        centre[2] = self._h(centre[:2])[0]
        self.anchor = centre if anchor is None else self.project(vector(anchor, 3, "anchor"))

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
        """``h, h_x, h_y, h_xx, h_xy, h_yy`` at ``u``."""
        s, x, y = self._spline, u[0], u[1]
        return np.array(
            [
                float(s(x, y, dx=i, dy=j, grid=False))
                for i, j in ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))
            ]
        )

    def surface_point(self, u: np.ndarray) -> np.ndarray:
        """``(x, y, h(x, y))``."""
        return np.array([u[0], u[1], float(self._spline(u[0], u[1], grid=False))])

    def chart(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, y) -> (x, y, h)`` and its rates."""
        h, hx, hy, hxx, hxy, hyy = self._h(np.asarray(u, dtype=float))
        d1 = np.array([[1.0, 0.0], [0.0, 1.0], [hx, hy]])
        d2 = np.zeros((3, 2, 2))
        d2[2] = [[hxx, hxy], [hxy, hyy]]
        return np.array([u[0], u[1], h]), d1, d2

    def geometry(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """``(d, n, H)`` at the foot point (the module's formulas)."""
        u = x[:2].copy()
        for _ in range(_FOOT_STEPS):
            p, P, P2 = self.chart(u)
            w = x - p
            A = P.T @ P - np.einsum("k,kij->ij", w, P2)
            step = np.linalg.solve(A, P.T @ w)
            u = u + step
            if step @ step < 1e-24:
                break
        p, P, P2 = self.chart(u)
        w = x - p
        A = P.T @ P - np.einsum("k,kij->ij", w, P2)
        nu = np.cross(P[:, 0], P[:, 1])
        length = float(np.sqrt(nu @ nu))
        N = -nu / length
        # nu_j = p_1j x p_2 + p_1 x p_2j
        nu_j = [np.cross(P2[:, 0, j], P[:, 1]) + np.cross(P[:, 0], P2[:, 1, j]) for j in (0, 1)]
        dN = -(np.eye(3) - np.outer(N, N)) @ np.column_stack(nu_j) / length
        return float(w @ N), N, dN @ np.linalg.solve(A, P.T)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description (the grid included)."""
        return {
            "type": "heightmap",
            "heights": self.heights.tolist(),
            "cell": self.cell,
            "origin": self.origin.tolist(),
            **super().to_dict(),
        }
