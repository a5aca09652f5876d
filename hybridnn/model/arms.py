"""Reference arms and perturbed copies of any arm.

- [`two_link_planar`][]: the paper's arm (Sec. 5), point masses at the link tips,
  gravity along -y; [`planar_chain_urdf`][] builds it (and any planar chain) with
  yourdfpy, so the paper's "incorrect dynamics" model is the same builder with other
  numbers ([`two_link_planar_urdf`][]).
- [`three_link_planar`][]: the smallest redundant case (n = 3, planar task m = 2).
- [`perturb_urdf`][] / [`perturbed`][]: masses and inertias scaled, per link or all.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yourdfpy
from lxml import etree

from hybridnn._checks import positive
from hybridnn.exceptions import ConfigurationError, RobotLoadError
from hybridnn.model.robot import RobotModel
from hybridnn.model.terms import Task

#: The paper's arm (Sec. 5): masses [kg], lengths [m], gravity [m/s^2].
PAPER_MASSES = (15.61, 11.36)
PAPER_LENGTHS = (0.432, 0.432)
PAPER_GRAVITY = 9.8
#: The gravity of the shipped planar arms: the paper's, along -y [m/s^2].
PLANAR_GRAVITY = (0.0, -PAPER_GRAVITY, 0.0)
#: The paper's "incorrect dynamics" parameters for the controller's model (Sec. 5).
PAPER_INCORRECT_MASSES = (14.0, 10.0)
PAPER_INCORRECT_LENGTHS = (0.4432, 0.4432)
#: The shipped redundant arm: masses [kg] and lengths [m].
THREE_LINK_MASSES = (8.0, 6.0, 4.0)
THREE_LINK_LENGTHS = (0.35, 0.3, 0.25)
#: Name of the tool frame of the planar chains.
PLANAR_TOOL_FRAME = "tool"


def robots_dir() -> Path:
    """The folder of shipped URDFs, in an installed package or in a checkout."""
    package = Path(__file__).resolve().parent.parent  # hybridnn/
    for candidate in (package / "_robots", package.parent / "robots"):
        if (candidate / "two_link_planar.urdf").is_file():
            return candidate
    raise RobotLoadError(f"shipped URDFs not found next to {package}")


def _pose(xyz: Sequence[float] = (0.0, 0.0, 0.0), pitch: float = 0.0) -> np.ndarray:
    """Homogeneous transform: translation ``xyz`` and a rotation ``pitch`` about y."""
    T = np.eye(4)
    c, s = math.cos(pitch), math.sin(pitch)
    T[:3, :3] = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    T[:3, 3] = xyz
    return T


def planar_chain_urdf(
    masses: Sequence[float], lengths: Sequence[float], name: str = "planar_chain"
) -> str:
    """URDF text of a planar chain of revolute z joints with point masses at the link tips.

    Link ``i`` runs along its local x axis; its mass sits at its tip (the model of the
    paper's Sec. 5). The tool frame [`PLANAR_TOOL_FRAME`][] is at the last tip. The
    visuals are primitive shapes (a cylinder per link, a sphere per mass).

    Args:
        masses: Point mass of each link [kg], all > 0.
        lengths: Length of each link [m], all > 0.
        name: The robot's name.

    Raises:
        ConfigurationError: for non-positive values or different lengths of the lists.
    """
    if len(masses) != len(lengths) or not masses:
        raise ConfigurationError(
            f"need as many masses as lengths (>= 1), got {len(masses)} and {len(lengths)}"
        )
    ms = [positive(m, f"masses[{i}]") for i, m in enumerate(masses)]
    ls = [positive(x, f"lengths[{i}]") for i, x in enumerate(lengths)]
    grey = yourdfpy.Material(name="grey", color=yourdfpy.Color(rgba=np.array([0.6, 0.6, 0.65, 1])))
    orange = yourdfpy.Material(
        name="orange", color=yourdfpy.Color(rgba=np.array([0.9, 0.5, 0.1, 1]))
    )
    links = [
        yourdfpy.Link(
            name="base",
            visuals=[
                yourdfpy.Visual(
                    name="base_visual",
                    geometry=yourdfpy.Geometry(box=yourdfpy.Box(size=np.array([0.08, 0.08, 0.04]))),
                    material=grey,
                )
            ],
        )
    ]
    joints = []
    parent = "base"
    for i, (m, length) in enumerate(zip(ms, ls, strict=True), start=1):
        link = f"link{i}"
        radius = 0.02
        links.append(
            yourdfpy.Link(
                name=link,
                inertial=yourdfpy.Inertial(
                    origin=_pose((length, 0.0, 0.0)), mass=m, inertia=np.zeros((3, 3))
                ),
                visuals=[
                    yourdfpy.Visual(
                        name=f"{link}_bar",
                        origin=_pose((length / 2, 0.0, 0.0), pitch=math.pi / 2),
                        geometry=yourdfpy.Geometry(
                            cylinder=yourdfpy.Cylinder(radius=radius, length=length)
                        ),
                        material=grey,
                    ),
                    yourdfpy.Visual(
                        name=f"{link}_mass",
                        origin=_pose((length, 0.0, 0.0)),
                        geometry=yourdfpy.Geometry(sphere=yourdfpy.Sphere(radius=0.035)),
                        material=orange,
                    ),
                ],
            )
        )
        joints.append(
            yourdfpy.Joint(
                name=f"joint{i}",
                type="revolute",
                parent=parent,
                child=link,
                origin=_pose((0.0 if i == 1 else ls[i - 2], 0.0, 0.0)),
                axis=np.array([0.0, 0.0, 1.0]),
                limit=yourdfpy.Limit(effort=1000.0, velocity=10.0, lower=-math.pi, upper=math.pi),
            )
        )
        parent = link
    links.append(yourdfpy.Link(name=PLANAR_TOOL_FRAME))
    joints.append(
        yourdfpy.Joint(
            name=f"{PLANAR_TOOL_FRAME}_joint",
            type="fixed",
            parent=parent,
            child=PLANAR_TOOL_FRAME,
            origin=_pose((ls[-1], 0.0, 0.0)),
        )
    )
    robot = yourdfpy.Robot(name=name, links=links, joints=joints, materials=[grey, orange])
    urdf = yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    return _xml_text(urdf)


def _xml_text(urdf: yourdfpy.URDF) -> str:
    tree = urdf.write_xml()
    return etree.tostring(tree, pretty_print=True, xml_declaration=True, encoding="utf-8").decode()


def two_link_planar_urdf(
    m1: float = PAPER_MASSES[0],
    m2: float = PAPER_MASSES[1],
    l1: float = PAPER_LENGTHS[0],
    l2: float = PAPER_LENGTHS[1],
) -> str:
    """URDF text of the paper's two-link arm with the given masses [kg] and lengths [m]."""
    return planar_chain_urdf([m1, m2], [l1, l2], name="two_link_planar")


def _planar(xml_or_path: str | Path, task: Task, **kwargs: Any) -> RobotModel:
    kwargs.setdefault("gravity", PLANAR_GRAVITY)
    if isinstance(xml_or_path, Path):
        return RobotModel.from_urdf(xml_or_path, PLANAR_TOOL_FRAME, task, **kwargs)
    return RobotModel.from_urdf_string(xml_or_path, PLANAR_TOOL_FRAME, task, **kwargs)


def two_link_planar(
    masses: Sequence[float] = PAPER_MASSES,
    lengths: Sequence[float] = PAPER_LENGTHS,
    task: Task = "planar",
    **kwargs: Any,
) -> RobotModel:
    """The paper's two-link arm (Sec. 5), gravity 9.8 m/s^2 along -y, planar task.

    With the default parameters it loads the shipped ``two_link_planar.urdf``; other
    masses [kg] or lengths [m] build the same arm with yourdfpy (the paper's
    "incorrect dynamics" model is ``two_link_planar(PAPER_INCORRECT_MASSES,
    PAPER_INCORRECT_LENGTHS)``).
    """
    if tuple(masses) == PAPER_MASSES and tuple(lengths) == PAPER_LENGTHS:
        return _planar(robots_dir() / "two_link_planar.urdf", task, **kwargs)
    return _planar(two_link_planar_urdf(*masses, *lengths), task, **kwargs)


def three_link_planar(task: Task = "planar", **kwargs: Any) -> RobotModel:
    """The shipped redundant planar arm (n = 3, m = 2), gravity 9.8 m/s^2 along -y."""
    return _planar(robots_dir() / "three_link_planar.urdf", task, **kwargs)


def planar_chain(n: int, total_length: float = 0.9, total_mass: float = 20.0) -> RobotModel:
    """A generated planar chain of ``n`` equal links (used to measure cost against n)."""
    if int(n) < 1:
        raise ConfigurationError(f"n must be >= 1, got {n!r}")
    n = int(n)
    xml = planar_chain_urdf([total_mass / n] * n, [total_length / n] * n, name=f"planar_{n}")
    return _planar(xml, "planar")


def perturb_urdf(
    xml: str, mass_scale: float = 1.0, link_scales: Mapping[str, float] | None = None
) -> str:
    """URDF text with every link's mass and inertia scaled (centres of mass unchanged).

    Args:
        xml: URDF text.
        mass_scale: Factor applied to every link with an inertial.
        link_scales: Per-link factors, applied on top of ``mass_scale``.

    Raises:
        ConfigurationError: for a non-positive factor or a link the URDF lacks.
        RobotLoadError: if the text does not parse.
    """
    scale = positive(mass_scale, "mass_scale")
    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(xml.encode()),
            build_scene_graph=False,
            load_meshes=False,
            filename_handler=yourdfpy.filename_handler_null,
        )
    except Exception as exc:  # yourdfpy raises lxml and its own errors
        raise RobotLoadError(f"cannot parse URDF for perturbation: {exc}") from exc
    per_link = dict(link_scales or {})
    names = [link.name for link in urdf.robot.links]
    for name in per_link:
        if name not in names:
            raise ConfigurationError(f"no link {name!r} to scale; links: {', '.join(names)}")
    for link in urdf.robot.links:
        if link.inertial is None or link.inertial.mass is None:
            continue
        k = scale * positive(per_link.get(link.name, 1.0), f"link_scales[{link.name!r}]")
        link.inertial.mass = link.inertial.mass * k
        if link.inertial.inertia is not None:
            link.inertial.inertia = np.asarray(link.inertial.inertia) * k
    return _xml_text(urdf)


def perturbed(
    robot: RobotModel, mass_scale: float = 1.0, link_scales: Mapping[str, float] | None = None
) -> RobotModel:
    """A copy of ``robot`` with masses and inertias scaled (see [`perturb_urdf`][]).

    Frame, task, gravity and locked joints stay those of ``robot``: this is the
    "incorrect dynamics" nominal model for any arm.
    """
    return robot.with_urdf(perturb_urdf(robot.urdf_text(), mass_scale, link_scales))
