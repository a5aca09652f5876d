"""An arm's joints as joints: one row per joint, its own coordinate, kind and URDF limits.

Pinocchio's configuration ``q`` is not a list of joint angles: a continuous (unbounded
revolute) joint takes two entries, ``(cos theta, sin theta)``, so the kinova of
example-robot-data has ``nq = 9`` for its six joints (``nv = 6``). Its position limits are
per entry of ``q`` (``-1.01 .. 1.01`` on a cosine), not per joint. [`JointTable`][] reads the
model once and answers per joint: its name, where it sits in ``q`` and ``v``, its kind
(``revolute``, ``continuous``, ``prismatic``), its range (None for a continuous joint), its
effort and speed limits; and, for a configuration or a whole run, each joint's coordinate
(a continuous joint's angle ``atan2(sin, cos)``, unwrapped along a trajectory), how far it
is beyond its range, and the configuration back from joint coordinates.

Every per-joint table, check and figure of the library (the range check of runs and of a
loop of one's own, ``hybridnn inspect``, joints.png, a run's ``joint_limits``) goes
through it; a run stores it ([`JointTable.to_dict`][]) so that a saved record is read
per joint without the arm.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from hybridnn.exceptions import ConfigurationError, InvalidJointError, ShapeError

JointKind = Literal["revolute", "continuous", "prismatic"]
#: The kinds of joint the table takes (one degree of freedom each).
JOINT_KINDS: tuple[JointKind, ...] = ("revolute", "continuous", "prismatic")
#: A position limit of this magnitude or more is Pinocchio's "none" [rad or m].
_NO_LIMIT = 1e10
#: Pinocchio's joint types by kind (their ``shortname()`` after ``JointModel``).
_PRISMATIC = ("PX", "PY", "PZ", "PrismaticUnaligned")


@dataclass(frozen=True)
class Joint:
    """One joint of an arm.

    Attributes:
        name: The URDF's name.
        kind: ``"revolute"`` (a bounded angle), ``"continuous"`` (an angle without range,
            stored in ``q`` as its cosine and sine) or ``"prismatic"`` (a length).
        q: Where the joint starts in ``q`` (a continuous joint takes ``q[q], q[q + 1]``).
        v: Its index in ``v`` (and in ``tau``).
        lower: Lower end of its range [rad or m]; None without one (a continuous joint).
        upper: Upper end of its range [rad or m]; None without one.
        effort: The URDF's effort limit [N m or N]; None without one.
        velocity: The URDF's speed limit [rad/s or m/s]; None without one.
    """

    name: str
    kind: JointKind
    q: int
    v: int
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None

    @property
    def unit(self) -> str:
        """``"m"`` for a prismatic joint, else ``"rad"``."""
        return "m" if self.kind == "prismatic" else "rad"

    @property
    def bounded(self) -> bool:
        """Whether the joint has a range (both ends)."""
        return self.lower is not None and self.upper is not None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able (None where a limit is absent)."""
        return {
            "name": self.name,
            "kind": self.kind,
            "q": self.q,
            "v": self.v,
            "lower": self.lower,
            "upper": self.upper,
            "effort": self.effort,
            "velocity": self.velocity,
        }


def _limit(value: float) -> float | None:
    return float(value) if math.isfinite(value) and abs(value) < _NO_LIMIT else None


def _positive(value: float) -> float | None:
    return float(value) if math.isfinite(value) and value > 0.0 else None


def _kind(joint: Any, name: str) -> JointKind:
    """A Pinocchio joint's kind; a joint of several degrees of freedom is refused."""
    short = joint.shortname().removeprefix("JointModel")
    if joint.nv == 1 and joint.nq == 2:
        return "continuous"
    if joint.nv == 1 and joint.nq == 1:
        return "prismatic" if short in _PRISMATIC else "revolute"
    raise ConfigurationError(
        f"joint {name!r} is a {short} joint ({joint.nq} configuration and {joint.nv} "
        f"velocity entries); an arm's joints are one of: {', '.join(JOINT_KINDS)}",
        param="joints",
    )


class JointTable(Sequence[Joint]):
    """The joints of an arm, in the order of ``v``.

    Build it with [`from_model`][hybridnn.model.joints.JointTable.from_model] (a Pinocchio
    model), [`from_dict`][hybridnn.model.joints.JointTable.from_dict] (what a run stored), or
    from [`Joint`][] rows. Indexing gives a [`Joint`][]; ``table["name"]`` one by name.

    Attributes:
        nq: Configuration size.
        nv: Velocity size (the number of joints).
    """

    def __init__(self, joints: Sequence[Joint], nq: int | None = None) -> None:
        """Check that the rows tile ``v`` (and ``q``) in order.

        Raises:
            ConfigurationError: for rows that do not follow one another in ``q`` and ``v``.
        """
        self._joints = tuple(joints)
        iq = 0
        for i, j in enumerate(self._joints):
            if j.v != i or j.q != iq or j.kind not in JOINT_KINDS:
                raise ConfigurationError(
                    f"joint {j.name!r} of kind {j.kind!r} at q[{j.q}], v[{j.v}]: expected "
                    f"q[{iq}], v[{i}] and a kind of {', '.join(JOINT_KINDS)}",
                    param="joints",
                )
            iq += 2 if j.kind == "continuous" else 1
        self.nq = iq if nq is None else int(nq)
        self.nv = len(self._joints)
        cols = [np.array([j.q for j in self._joints], dtype=int)]
        self._angle = np.array([j.kind == "continuous" for j in self._joints], dtype=bool)
        cols.append(cols[0] + self._angle)  # the sine's column of a continuous joint
        self._first, self._second = cols
        self.lower = np.array([np.nan if j.lower is None else j.lower for j in self._joints])
        self.upper = np.array([np.nan if j.upper is None else j.upper for j in self._joints])

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_model(cls, model: pin.Model) -> JointTable:
        """The joints of a Pinocchio model (its universe left out).

        Raises:
            ConfigurationError: for a joint of several degrees of freedom (a free flyer, a
                spherical joint), naming it.
        """
        rows = []
        for jid in range(1, model.njoints):
            joint, name = model.joints[jid], model.names[jid]
            kind = _kind(joint, name)
            iq, iv = joint.idx_q, joint.idx_v
            bounded = kind != "continuous"
            lo = _limit(model.lowerPositionLimit[iq]) if bounded else None
            hi = _limit(model.upperPositionLimit[iq]) if bounded else None
            if lo is not None and hi is not None and hi <= lo:  # an empty range: none given
                lo = hi = None
            rows.append(
                Joint(
                    name,
                    kind,
                    iq,
                    iv,
                    lo,
                    hi,
                    _positive(model.effortLimit[iv]),
                    _positive(model.velocityLimit[iv]),
                )
            )
        return cls(rows, model.nq)

    @classmethod
    def from_dict(cls, rows: Sequence[dict[str, Any]]) -> JointTable:
        """The table a run stored ([`to_dict`][hybridnn.model.joints.JointTable.to_dict]).

        Raises:
            ConfigurationError: for rows that are not a table's.
        """
        try:
            joints = [
                Joint(
                    str(r["name"]),
                    r["kind"],
                    int(r["q"]),
                    int(r["v"]),
                    *(None if r.get(k) is None else float(r[k]) for k in ("lower", "upper")),
                    *(None if r.get(k) is None else float(r[k]) for k in ("effort", "velocity")),
                )
                for r in rows
            ]
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigurationError(f"not a joint table: {exc}", param="joints") from exc
        return cls(joints)

    @classmethod
    def from_ranges(
        cls, names: Sequence[str], lower: Sequence[float | None], upper: Sequence[float | None]
    ) -> JointTable:
        """Joints whose coordinates are ``q`` itself (``nq = nv``), with these ranges.

        What a run saved before runs stored their table holds: names and a range per
        entry of ``q``.
        """
        return cls(
            [
                Joint(n, "revolute", i, i, _none(lo), _none(hi), None, None)
                for i, (n, lo, hi) in enumerate(zip(names, lower, upper, strict=True))
            ]
        )

    def to_dict(self) -> list[dict[str, Any]]:
        """JSON-able rows, one per joint."""
        return [j.to_dict() for j in self._joints]

    # ------------------------------------------------------------------ rows
    def __len__(self) -> int:
        return len(self._joints)

    def __iter__(self) -> Iterator[Joint]:
        return iter(self._joints)

    def __getitem__(self, key: Any) -> Any:
        """A joint by index (a slice gives a tuple) or by name.

        Raises:
            InvalidJointError: for a name the table does not have (lists the joints).
        """
        if isinstance(key, str):
            for j in self._joints:
                if j.name == key:
                    return j
            raise InvalidJointError(key, self.names)
        return self._joints[key]

    @property
    def names(self) -> list[str]:
        """The joints' names, in the order of ``v``."""
        return [j.name for j in self._joints]

    @property
    def bounded(self) -> np.ndarray:
        """Which joints have a range ``(nv,)``."""
        return np.isfinite(self.lower) & np.isfinite(self.upper)

    def q_bounded(self) -> np.ndarray:
        """Which entries of ``q`` are a bounded joint's coordinate ``(nq,)``."""
        mask = np.zeros(self.nq, dtype=bool)
        mask[self._first[self.bounded]] = True
        return mask

    # ------------------------------------------------------------------ coordinates
    def _q(self, q: npt.ArrayLike) -> np.ndarray:
        arr = np.asarray(q, dtype=float)
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.nq:
            raise ShapeError(
                f"expected q of shape ({self.nq},) or (N, {self.nq}), got {arr.shape}", param="q"
            )
        return arr

    def positions(self, q: npt.ArrayLike) -> np.ndarray:
        """Each joint's coordinate [rad or m] at ``q`` ``(nq,)`` or ``(N, nq)``.

        A continuous joint's is ``atan2(sin, cos)`` in ``(-pi, pi]``; the others' their
        entry of ``q``.

        Raises:
            ShapeError: for a ``q`` of the wrong width.
        """
        arr = self._q(q)
        first, second = arr[..., self._first], arr[..., self._second]
        return np.where(self._angle, np.arctan2(second, first), first)

    def unwrapped(self, q: npt.ArrayLike) -> np.ndarray:
        """The joints' coordinates along a trajectory ``(N, nq)``, continuous ones unwrapped.

        A continuous joint turning past ``+-pi`` goes on (``3.2`` rad, not ``-3.08``): the
        angle it has turned, from its first sample's value in ``(-pi, pi]``.

        Raises:
            ShapeError: for a ``q`` that is not ``(N, nq)``.
        """
        arr = self._q(q)
        if arr.ndim != 2:
            raise ShapeError(f"expected q of shape (N, {self.nq}), got {arr.shape}", param="q")
        pos = self.positions(arr)
        if len(pos) and self._angle.any():
            pos[:, self._angle] = np.unwrap(pos[:, self._angle], axis=0)
        return pos

    def configuration(
        self, positions: npt.ArrayLike, template: npt.ArrayLike | None = None
    ) -> np.ndarray:
        """The configuration ``(nq,)`` whose joint coordinates are ``positions`` ``(nv,)``.

        ``template``: a configuration whose other entries are kept (none: the table
        covers all of ``q``).

        Raises:
            ShapeError: for a ``positions`` of the wrong length.
        """
        p = np.asarray(positions, dtype=float)
        if p.shape != (self.nv,):
            raise ShapeError(
                f"expected joint positions of shape ({self.nv},), got {p.shape}", param="positions"
            )
        q = np.zeros(self.nq) if template is None else np.array(self._q(template), dtype=float)
        q[self._first] = np.where(self._angle, np.cos(p), p)
        q[self._second[self._angle]] = np.sin(p[self._angle])
        return q

    def into_range(self, q: npt.ArrayLike) -> np.ndarray:
        """``q`` with each revolute joint outside its range turned by whole turns into it.

        The same pose (a turn of ``2 pi`` changes no link), read as the joint reads it: an
        arm whose joint runs ``0.33 .. 5.95`` rad reports ``4.71``, not ``-1.57``. A joint no
        whole turn brings inside is left where it is.

        Raises:
            ShapeError: for a ``q`` that is not ``(nq,)``.
        """
        out = np.array(self._q(q), dtype=float)
        if out.ndim != 1:
            raise ShapeError(f"expected q of shape ({self.nq},), got {out.shape}", param="q")
        for j in self._joints:
            lo, hi, x = j.lower, j.upper, float(out[j.q])
            if j.kind != "revolute" or lo is None or hi is None or lo <= x <= hi:
                continue
            turned = x + 2.0 * math.pi * math.ceil((lo - x) / (2.0 * math.pi))
            if turned <= hi:
                out[j.q] = turned
        return out

    def excess(self, positions: npt.ArrayLike) -> np.ndarray:
        """How far each coordinate is beyond its range [rad or m]: > 0 outside, NaN without one.

        A joint with one end only is held to that end.
        """
        p = np.asarray(positions, dtype=float)
        return np.fmax(self.lower - p, p - self.upper)

    def clip(self, positions: npt.ArrayLike) -> np.ndarray:
        """The coordinates brought inside their ranges (a continuous joint's left as it is)."""
        p = np.asarray(positions, dtype=float)
        lo = np.where(np.isfinite(self.lower), self.lower, -np.inf)
        hi = np.where(np.isfinite(self.upper), self.upper, np.inf)
        return np.clip(p, lo, hi)

    def margin(self, positions: npt.ArrayLike) -> float:
        """The smallest distance to an end of a range, as a share of that range (0.5 none)."""
        b = self.bounded
        if not b.any():
            return 0.5
        p = np.asarray(positions, dtype=float)[..., b]
        lo, hi = self.lower[b], self.upper[b]
        return float(np.min(np.minimum(p - lo, hi - p) / (hi - lo)))


def _none(value: float | None) -> float | None:
    return None if value is None else _limit(float(value))


__all__ = ["JOINT_KINDS", "Joint", "JointKind", "JointTable"]
