"""From a wrist sensor's reading to what the law needs: the contact, zeroed and compensated.

A reading carries, besides the contact, the sensor's offset and the tool's own wrench (its
weight and its inertia, Eq. 1 of [`hybridnn.model.wrist`][hybridnn.model.wrist]), in the
sensor's axes. [`WristCompensation`][] removes both and transports the rest to the tool
point in world axes; the force along the contact's normals is what the law feeds back.
Those normals are the contact's where the tool is: a plane's (or each of several planes')
own, a curved surface's (sphere, cylinder, height map, implicit) local normal at the tool
point of each reading, so the measured force is the one the surface pushes with however far
the normal has turned from the start. A loop of one's own calls it once per control step::

    comp = WristCompensation(mount, surface, period=1e-3)
    comp.zero(q, readings)            # off the surface, at rest: the offset
    m = comp.measurement(t, q, v, reading)
    out = controller.step(m)

The joint acceleration the tool's inertial wrench needs is estimated by the backward
difference of the measured velocity over the control period. A reading at the sensor's
range on any axis, or with a NaN, becomes a NaN measurement: the controller's
[`SampleGuard`][hybridnn.control.guard.SampleGuard] holds the last good one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from hybridnn._checks import per_axis, positive
from hybridnn.control.interface import Measurement
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.curved import CurvedSurface
from hybridnn.model.surface import Planes, PlaneSurface, Surface
from hybridnn.model.wrist import WristMount

#: The contact's normals ``(p, 3)`` at a tool point ``(3,)`` [m].
NormalsAt = Callable[[np.ndarray], np.ndarray]


def normals_at(normals: Surface | npt.ArrayLike) -> NormalsAt | np.ndarray:
    """The contact's normals: a curved surface's at the tool point, else fixed ``(p, 3)``.

    Args:
        normals: A surface (a plane, several planes, or a curved surface: its local normal
            at the tool) or the fixed normals ``(p, 3)`` of a contact that does not turn.

    Raises:
        ConfigurationError: for normals that are not rows of 3 numbers.
    """
    if isinstance(normals, CurvedSurface):
        curved = normals
        return lambda x: curved.normal_at(x)[None, :]
    if isinstance(normals, PlaneSurface | Planes):
        return normals.normals
    n = np.atleast_2d(np.asarray(normals, dtype=float))
    if n.ndim != 2 or n.shape[1] != 3 or not np.all(np.isfinite(n)):
        raise ConfigurationError(
            f"normals must be a surface or rows of 3 finite numbers (p, 3), got shape {n.shape}",
            param="normals",
        )
    return n


class WristCompensation:
    """A wrist sensor's readings as the contact measurement the controller takes.

    Args:
        mount: The sensor and the tool as the controller knows them.
        normals: The contact: its surface (a plane, planes, or a curved surface, whose
            normal is taken at the tool point of each reading) or fixed normals ``(p, 3)``;
            the measured force is the contact force split along them.
        period: The control period [s] (the velocity's backward difference).
        compensate: Remove the tool's own wrench (gravity, and with ``inertial`` its
            motion); without, the zeroed reading is taken for the contact.
        inertial: Remove the tool's inertial wrench too.
        offset: The sensor's offset ``(6,)`` if known (else zero until [`zero`][]).
        limit: The sensor's range per axis ``(6,)`` [N, N m] (None: no range).
    """

    def __init__(
        self,
        mount: WristMount,
        normals: Surface | npt.ArrayLike,
        period: float,
        *,
        compensate: bool = True,
        inertial: bool = True,
        offset: npt.ArrayLike | None = None,
        limit: npt.ArrayLike | None = None,
    ) -> None:
        """Store the mount and the settings; no reading seen yet."""
        self.mount = mount
        at = normals_at(normals)
        self._normals_at: NormalsAt | None = None if isinstance(at, np.ndarray) else at
        self._split = np.linalg.pinv(at.T) if isinstance(at, np.ndarray) else np.zeros((1, 3))
        self.period = positive(period, "period")
        self.compensate, self.inertial = bool(compensate), bool(inertial)
        self.offset = np.zeros(6) if offset is None else per_axis(offset, "offset")
        self.limit = None if limit is None else per_axis(limit, "limit")
        self._v_prev: np.ndarray | None = None

    def zero(self, q: npt.ArrayLike, readings: Sequence[npt.ArrayLike]) -> np.ndarray:
        """Set the offset from readings at rest at ``q``, off the surface; returns it.

        The offset is their mean less the tool's weight there (less nothing without
        ``compensate``: the weight is then zeroed with the offset, right at ``q`` only).

        Raises:
            ConfigurationError: for no reading, or readings not ``(6,)`` each.
        """
        r = np.asarray(readings, dtype=float)
        if r.ndim != 2 or r.shape[0] == 0 or r.shape[1] != 6:
            raise ConfigurationError(
                f"zeroing needs readings of shape (k, 6), k >= 1; got {r.shape}", param="readings"
            )
        qa = np.asarray(q, dtype=float)
        rest = np.zeros(self.mount.robot.nv)
        weight = self.mount.tool_wrench(qa, rest, rest) if self.compensate else 0.0
        self.offset = r.mean(axis=0) - weight
        return self.offset.copy()

    def measurement(
        self, t: float, q: np.ndarray, v: np.ndarray, reading: npt.ArrayLike
    ) -> Measurement:
        """The controller's measurement at ``t`` from the reading (NaN if it is bad)."""
        r = np.asarray(reading, dtype=float)
        accel = (
            (v - self._v_prev) / self.period
            if self._v_prev is not None and self.inertial
            else np.zeros_like(v)
        )
        self._v_prev = v.copy()
        if not np.all(np.isfinite(r)) or (
            self.limit is not None and np.any(np.abs(r) >= self.limit)
        ):
            nan = np.full(6, np.nan)
            return Measurement(t, q, v, self._split @ nan[:3], nan)
        w, tool = self.mount.contact(q, v, accel, r - self.offset, own=self.compensate)
        return Measurement(t, q, v, self.split(tool) @ w[:3], w)

    def split(self, tool: np.ndarray) -> np.ndarray:
        """``pinv(N^T)`` ``(p, 3)``: a force ``f`` at the tool point ``tool`` along the normals.

        A curved surface's normal is its local one at ``tool`` [m] (``F = n(x) . f``); a
        plane's is fixed.
        """
        if self._normals_at is not None:  # one unit normal: pinv(n^T) = n
            self._split = self._normals_at(tool)
        return self._split
