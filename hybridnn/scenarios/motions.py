"""The desired paths of a ``[motion]`` section: one entry per kind, with the keys it needs.

Adding a kind of path is one entry of [`MOTION_KINDS`][] (a builder from the section's
values to a [`Profile`][], and the key groups of which one
must be given), plus its keys in [`MotionSection`][hybridnn.scenarios.config.MotionSection].
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from hybridnn.control.references import (
    Circle,
    ExponentialApproach,
    Hold,
    Line,
    Profile,
    Reference,
)
from hybridnn.control.surface_path import SurfacePath
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.curved import CurvedSurface
from hybridnn.model.rotations import tool_axis_rotation
from hybridnn.model.surface import Surface, tangent_projector

if TYPE_CHECKING:
    from hybridnn.scenarios.config import MotionSection

T = TypeVar("T")
#: ``(the [motion] section, start point on the surface, surface) -> Profile``.
Builder = Callable[["MotionSection", np.ndarray, Surface], Profile]


@dataclass(frozen=True)
class MotionKind:
    """A kind of desired path.

    Attributes:
        build: ``(the section, start point on the surface, surface) -> Profile`` (3-D).
        needs: Groups of keys; a section of this kind must give every key of one group.
    """

    build: Builder
    needs: tuple[tuple[str, ...], ...] = ()


def _xyz(v: list[float]) -> np.ndarray:
    return np.asarray(v + [0.0] * (3 - len(v)), dtype=float)


def _tangent(v: list[float], surface: Surface) -> np.ndarray:
    """``v`` projected on the directions free of force (the plane, or the planes' edge)."""
    a = tangent_projector(surface) @ _xyz(v)
    if np.linalg.norm(a) < 1e-12:
        raise ConfigurationError(
            f"direction {v} has no part along the surface (it is along the normal(s))",
            param="direction",
        )
    return a / np.linalg.norm(a)


def _axes(surface: Surface, hint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if surface.p != 1:
        raise ConfigurationError("a circle needs one plane (two free directions)", param="type")
    R = tool_axis_rotation(surface.normals[0], hint)
    return R[:, 0], R[:, 1]


def _given(value: T | None, key_name: str) -> T:
    """A key the kind needs (`MotionSection` checks it)."""
    if value is None:
        raise ConfigurationError("needed by this kind of path", param=key_name)
    return value


def _hold(m: MotionSection, start: np.ndarray, surface: Surface) -> Profile:
    return Hold(start)


def _line(m: MotionSection, start: np.ndarray, surface: Surface) -> Profile:
    if m.direction is not None:
        direction = _tangent(m.direction, surface)
        speed = _given(m.speed, "speed")
        return Line(start, direction, speed, m.ramp, length=m.length, profile=m.profile)
    end = surface.project(_xyz(_given(m.end, "end")))
    return Line.to_point(start, end, _given(m.time, "time"), profile=m.profile, ramp=m.ramp)


def _circle(m: MotionSection, start: np.ndarray, surface: Surface) -> Profile:
    hint = _tangent(m.axis, surface) if m.axis is not None else np.array([1.0, 0.0, 0.0])
    a1, a2 = _axes(surface, hint)
    if m.center is None:
        center = start - _given(m.radius, "radius") * a1
    else:
        center = surface.project(_xyz(m.center))
        if np.linalg.norm(start - center) > 1e-9:
            a1, a2 = _axes(surface, start - center)
    return Circle(center, _given(m.radius, "radius"), _given(m.period, "period"), a1, a2, m.ramp)


def _exponential(m: MotionSection, start: np.ndarray, surface: Surface) -> Profile:
    return ExponentialApproach(start, surface.project(_xyz(_given(m.target, "target"))), m.rate)


def _surface_path(m: MotionSection, start: np.ndarray, surface: Surface) -> Profile:
    if not isinstance(surface, CurvedSurface):
        raise ConfigurationError(
            'a path in the surface\'s coordinates needs a curved surface; on planes use "line" '
            'or "circle"',
            param="type",
        )
    return SurfacePath(
        surface, _given(m.coords, "coords"), _given(m.coord_rates, "coord_rates"), m.ramp
    )


#: Every kind of path a scenario can name.
MOTION_KINDS: dict[str, MotionKind] = {
    "hold": MotionKind(_hold),
    "line": MotionKind(_line, (("direction", "speed"), ("end", "time"))),
    "circle": MotionKind(_circle, (("radius", "period"),)),
    "exponential": MotionKind(_exponential, (("target",),)),
    "surface": MotionKind(_surface_path, (("coords", "coord_rates"),)),
}
MOTIONS = tuple(MOTION_KINDS)


@dataclass(frozen=True)
class _Planar:
    """The x-y rows of a 3-D profile (for planar tasks)."""

    inner: Profile

    def __call__(self, t: float) -> Reference:
        ref = self.inner(t)
        return Reference(ref.value[:2], ref.rate[:2], ref.accel[:2])


def motion_profile(m: MotionSection, start: np.ndarray, surface: Surface, nx: int) -> Profile:
    """The desired path of a ``[motion]`` section, in the first ``nx`` world coordinates."""
    profile = MOTION_KINDS[m.type].build(m, start, surface)
    return profile if nx == 3 else _Planar(profile)
