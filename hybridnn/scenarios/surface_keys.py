"""``[surface]``: the contact's keys, planes and curved surfaces alike.

A plane (``type = "plane"``) or several (``"planes"``) take ``point``, ``normal`` and
``stiffness``; a sphere takes ``center``, ``radius`` and ``side``; a cylinder ``point`` (on
its axis), ``axis``, ``radius`` and ``side``; a height map ``heights`` (a ``.npy`` file,
an image whose grey levels times ``scale`` are the heights, or a table of numbers),
``cell`` and ``origin`` ([`hybridnn.model.curved`][hybridnn.model.curved],
[`hybridnn.model.heightmap`][hybridnn.model.heightmap]). Each builder refuses the keys of
another kind.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from hybridnn.model.curved import SIDES
from hybridnn.scenarios.keys import REQUIRED, key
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
    center: list[float] | None = key(None, "sphere: its centre [m]")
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
        "or a table [m]; heights[i][j] at origin + cell (i, j)",
    )
    cell: float | None = key(None, "heightmap: the grid's spacing [m]")
    origin: list[float] = key([0.0, 0.0], "heightmap: where heights[0][0] is, (x, y) [m]")
    scale: float = key(1.0, "heightmap: metres per grey level of an image (1 = white)")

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
