"""Compliant contact surfaces (Eq. 5-6).

A plane through ``point`` with unit ``normal`` pointing *into* the surface (the
direction in which the tool pushes). The tool's penetration is
``d = normal . (p - point)`` and the surface answers with the unilateral force
``F = stiffness * max(d, 0)``: nothing while the tool is in free space. The
controller sees the paper's ``K = stiffness * [normal^T, 0]`` (``p = 1`` force
direction) and ``Fbar = [normal; 0] F`` in task coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Union

import numpy as np
import numpy.typing as npt

from hybridnn._checks import positive
from hybridnn.exceptions import ConfigurationError, ShapeError
from hybridnn.model.terms import TASK_DIMS

if TYPE_CHECKING:
    from hybridnn.model.curved import CurvedSurface


def _vec3(value: npt.ArrayLike, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).ravel()
    if arr.shape == (2,):
        arr = np.r_[arr, 0.0]
    if arr.shape != (3,):
        raise ShapeError(
            f"expected {name} of shape (2,) or (3,), got {np.shape(value)}", param=name
        )
    if not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{name} must be finite, got {value!r}", param=name)
    return arr


@dataclass(frozen=True)
class PlaneSurface:
    """A compliant plane (Eq. 5): ``F = stiffness * max(normal . (p - point), 0)``.

    Attributes:
        point: A point of the undeformed surface [m] (2-vectors get z = 0).
        normal: Direction the tool pushes into the surface; normalised on creation.
        stiffness: Surface stiffness ``kappa`` [N/m], > 0.
        p: Number of controlled force directions (always 1 for a plane).
    """

    point: np.ndarray
    normal: np.ndarray
    stiffness: float
    p: int = field(default=1, init=False)

    def __init__(self, point: npt.ArrayLike, normal: npt.ArrayLike, stiffness: float) -> None:
        """Check and store the plane.

        Raises:
            ConfigurationError: for a zero or non-finite normal or a non-positive stiffness.
            ShapeError: for a point or normal that is not a 2- or 3-vector.
        """
        n = _vec3(normal, "normal")
        length = float(np.linalg.norm(n))
        if length < 1e-12:
            raise ConfigurationError(f"normal must be non-zero, got {normal!r}", param="normal")
        object.__setattr__(self, "point", _vec3(point, "point"))
        object.__setattr__(self, "normal", n / length)
        object.__setattr__(self, "stiffness", positive(stiffness, "stiffness"))
        object.__setattr__(self, "p", 1)

    def penetration(self, position: np.ndarray) -> float:
        """Signed depth of the tool point below the surface [m] (negative: free space)."""
        return float(self.normal @ (position - self.point))

    def project(self, point: np.ndarray) -> np.ndarray:
        """The point of the undeformed surface nearest to ``point`` ``(3,)`` [m]."""
        return point - self.penetration(point) * self.normal

    def force(self, position: np.ndarray) -> float:
        """Contact force magnitude [N], zero out of contact (Eq. 5, unilateral)."""
        return self.stiffness * max(self.penetration(position), 0.0)

    def task_normal(self, task: str) -> np.ndarray:
        """The normal in task coordinates: ``(m,)``, zero in orientation rows.

        Raises:
            ConfigurationError: for a planar task whose normal leaves the x-y plane.
        """
        m = TASK_DIMS[task]
        if task == "planar":
            if abs(self.normal[2]) > 1e-9:
                raise ConfigurationError(
                    f"a planar task needs a normal in the x-y plane, got {self.normal.tolist()}",
                    param="normal",
                )
            return self.normal[:2].copy()
        out = np.zeros(m)
        out[:3] = self.normal
        return out

    def K(self, task: str) -> np.ndarray:
        """The paper's ``K`` (Eq. 6): ``(1, m)``, so that ``F = K (x - x_e)`` in contact."""
        return self.stiffness * self.task_normal(task)[None, :]

    # The vectorised view every surface has (one row per force direction, p = 1 here).
    @property
    def planes(self) -> tuple[PlaneSurface, ...]:
        """The planes of the contact: this one."""
        return (self,)

    def forces(self, position: np.ndarray) -> np.ndarray:
        """Contact force along each direction ``(p,)`` [N]."""
        return np.array([self.force(position)])

    def task_normals(self, task: str) -> np.ndarray:
        """The normals in task coordinates ``(p, m)``."""
        return self.task_normal(task)[None, :]

    @property
    def normals(self) -> np.ndarray:
        """The world normals ``(p, 3)``."""
        return self.normal[None, :]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description."""
        return {
            "type": "plane",
            "point": self.point.tolist(),
            "normal": self.normal.tolist(),
            "stiffness": self.stiffness,
        }


#: Normals whose smallest singular value is below this are refused as dependent.
MIN_NORMAL_SPREAD = 0.1


class Planes:
    """A contact of several compliant planes (a corner, a groove), each unilateral on its own.

    The force along plane ``i`` is ``k_i max(n_i . (p - point_i), 0)`` (Eq. 5 per row), so
    ``K`` (Eq. 6) is ``(p, m)`` with rows ``k_i n_i^T``: the paper's ``F = K (x - x_e)`` for
    ``p`` force directions. A plane the tool leaves has no force while the others hold.

    Args:
        planes: Two or three planes (one is a [`PlaneSurface`][]).

    Raises:
        ConfigurationError: for more than three planes or normals that are (almost)
            dependent (their smallest singular value below [`MIN_NORMAL_SPREAD`][]).
    """

    def __init__(self, planes: list[PlaneSurface] | tuple[PlaneSurface, ...]) -> None:
        planes = tuple(planes)
        if not 1 <= len(planes) <= 3:
            raise ConfigurationError(
                f"a contact has 1 to 3 planes (force directions), got {len(planes)}",
                param="normal",
            )
        N = np.array([pl.normal for pl in planes])
        spread = float(np.linalg.svd(N, compute_uv=False)[-1])
        if spread < MIN_NORMAL_SPREAD:
            raise ConfigurationError(
                f"the planes' normals {N.round(3).tolist()} are almost dependent (smallest "
                f"singular value {spread:.3g} < {MIN_NORMAL_SPREAD:g}): their forces cannot be "
                "told apart; use fewer planes or normals further apart",
                param="normal",
            )
        self._planes = planes
        self.p = len(planes)

    @property
    def planes(self) -> tuple[PlaneSurface, ...]:
        """The planes."""
        return self._planes

    @property
    def normals(self) -> np.ndarray:
        """The world normals ``(p, 3)``."""
        return np.array([pl.normal for pl in self._planes])

    @property
    def stiffness(self) -> float:
        """The stiffest plane's stiffness [N/m] (for the checks that take one)."""
        return max(pl.stiffness for pl in self._planes)

    def forces(self, position: np.ndarray) -> np.ndarray:
        """Contact force along each plane's normal ``(p,)`` [N]."""
        return np.array([pl.force(position) for pl in self._planes])

    def task_normals(self, task: str) -> np.ndarray:
        """The normals in task coordinates ``(p, m)``."""
        return np.array([pl.task_normal(task) for pl in self._planes])

    def K(self, task: str) -> np.ndarray:
        """``K`` (Eq. 6): ``(p, m)``, rows ``k_i n_i^T``."""
        return np.array([pl.K(task)[0] for pl in self._planes])

    def project(self, point: np.ndarray) -> np.ndarray:
        """The point where every plane holds that is nearest to ``point`` (their meet)."""
        N = self.normals
        b = np.array([pl.normal @ pl.point for pl in self._planes])
        return point - N.T @ np.linalg.solve(N @ N.T, N @ point - b)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description."""
        return {"type": "planes", "planes": [pl.to_dict() for pl in self._planes]}


#: A contact: one plane, several, or a curved surface ([`hybridnn.model.curved`][]).
Surface = Union[PlaneSurface, Planes, "CurvedSurface"]  # noqa: UP007 - a forward reference


def tangent_projector(surface: Surface) -> np.ndarray:
    """``(3, 3)`` projector onto the directions free of force (the planes' meet)."""
    N = surface.normals
    return np.eye(3) - N.T @ np.linalg.solve(N @ N.T, N)
