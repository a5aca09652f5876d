"""``[surface]``: the contact's keys, planes and curved surfaces alike.

A plane (``type = "plane"``) or several (``"planes"``) take ``point``, ``normal`` and
``stiffness``; a sphere takes ``center``, ``radius`` and ``side``; a cylinder ``point`` (on
its axis), ``axis``, ``radius`` and ``side``; a height map ``heights`` (a ``.npy`` file,
an image whose grey levels times ``scale`` are the heights, or a table of numbers),
``cell`` and ``origin`` ([`hybridnn.model.curved`][hybridnn.model.curved],
[`hybridnn.model.heightmap`][hybridnn.model.heightmap]). Each builder refuses the keys of
another kind.

The solid behind the surface ([`hybridnn.model.workpiece`][hybridnn.model.workpiece]) has
its own keys: a plane's table ``size``, ``thickness`` and ``center``, a pipe's ``length``, a
height map's ``thickness``; ``clearance`` is what the arm's links keep from it
([`hybridnn.simulation.collisions`][hybridnn.simulation.collisions]).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from hybridnn._checks import positive
from hybridnn.model.curved import SIDES
from hybridnn.model.workpiece import workpiece_of
from hybridnn.scenarios.keys import REQUIRED, default_of, key, word_or_number
from hybridnn.scenarios.registry import SURFACES


@dataclass(kw_only=True)
class SurfaceSection:
    """``[surface]``: the compliant surface (Eq. 5): planes, or a curved one."""

    type: str = key(
        "plane",
        '"plane", "planes" (lists: one per plane), "sphere", "cylinder", "heightmap", or a '
        "registered surface",
        choices=SURFACES,
    )
    point: list[float] | list[list[float]] | None = key(
        None,
        "plane: a point of the undeformed surface [m] (planes: one per plane, or one for all); "
        "cylinder: a point of its axis",
    )
    normal: list[float] | list[list[float]] | None = key(
        None, "plane: direction the tool pushes into the surface (planes: one per plane)"
    )
    stiffness: float | list[float] = key(
        REQUIRED, "surface stiffness [N/m] (planes: one per plane, or one for all)"
    )
    friction: float | list[float] = key(
        0.0, "Coulomb friction coefficient mu (0: the paper's; planes: one per plane)"
    )
    slip_speed: float | None = key(None, "built-in plant: that friction's slip speed [m/s]")
    center: list[float] | list[list[float]] | None = key(
        None,
        "sphere: its centre [m]; plane: where the table's top face is centred (planes: one "
        "per plane, or one for all), default: under the middle of the desired path [m]",
    )
    radius: float | None = key(None, "sphere, cylinder: the radius [m]")
    axis: list[float] | None = key(None, "cylinder: its axis' direction")
    side: str = key(
        "outside",
        "sphere, cylinder: the tool presses in from outside, or out from inside",
        choices=SIDES,
    )
    heights: str | list[list[float]] | None = key(
        None,
        "heightmap: z = h(x, y) on a grid: a .npy file, an image (grey level times scale) "
        "or a table [m]; `heights[i][j]` at origin + cell (i, j)",
    )
    cell: float | None = key(None, "heightmap: the grid's spacing [m]")
    origin: list[float] = key([0.0, 0.0], "heightmap: where `heights[0][0]` is, (x, y) [m]")
    scale: float = key(1.0, "heightmap: metres per grey level of an image (1 = white)")
    size: list[float] | list[list[float]] = key(
        list(default_of(workpiece_of, "size")),
        "plane: the table's sides [m], the first along world x projected on it (world y for "
        "a normal along x), the second across (planes: one pair per plane, or one for all)",
    )
    thickness: float | list[float] = key(
        default_of(workpiece_of, "thickness"),
        "plane: the table's thickness behind the surface (planes: one per plane, or one); "
        "heightmap: the solid below its lowest point [m]",
    )
    length: float = key(
        default_of(workpiece_of, "length"), "cylinder: the pipe's length, centred at point [m]"
    )
    clearance: float | str = key(
        0.0,
        "the least distance every link but the tool keeps from the solid behind the surface "
        '(checked along the path before the run and during it) [m]; "none": not checked',
    )

    def __post_init__(self) -> None:
        word_or_number(self.clearance, "clearance", ("none",))
        if not isinstance(self.clearance, str):
            positive(self.clearance, "clearance", allow_zero=True)

    def given_keys(self) -> list[str]:
        """The keys set away from their defaults (a builder refuses another kind's)."""
        defaults = SurfaceSection(stiffness=self.stiffness)
        out = []
        for f in fields(self):
            if f.name not in ("type", "stiffness") and getattr(self, f.name) != getattr(
                defaults, f.name
            ):
                out.append(f.metadata["name"] or f.name)
        return out
