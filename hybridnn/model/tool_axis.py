"""The tool axis of a pose task: which axis of the tool frame is put along the surface normal.

A pose task holds the tool frame's orientation; the axis named here (``"z"`` by default,
as most URDFs' flange frames point out of the flange along z; the z1's frames point along
``"x"``) is turned onto the normal, the direction the tool pushes, and the other two axes
stay as close as they can to a reference orientation (the start's):
[`tool_rotation`][hybridnn.model.tool_axis.tool_rotation].
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from hybridnn.exceptions import ConfigurationError
from hybridnn.model.robot import RobotModel
from hybridnn.model.rotations import tool_axis_rotation

#: The tool axes a pose task can put along the normal, and the default.
TOOL_AXES = ("z", "x", "y", "-z", "-x", "-y")
TOOL_AXIS = "z"
_INDEX = {"x": 0, "y": 1, "z": 2}
#: The joint "behind" the tool is the first one up the chain at least this far from it [m].
BEHIND = 0.01


def axis_index(name: str) -> tuple[int, float]:
    """The column of the tool's rotation matrix a tool axis names, and its sign.

    Raises:
        ConfigurationError: for a name not in [`TOOL_AXES`][hybridnn.model.tool_axis.TOOL_AXES].
    """
    if name not in TOOL_AXES:
        raise ConfigurationError(
            f"tool_axis must be one of {', '.join(TOOL_AXES)}, got {name!r}", param="tool_axis"
        )
    return _INDEX[name[-1]], -1.0 if name.startswith("-") else 1.0


def axis_of(rotation: npt.ArrayLike, name: str) -> np.ndarray:
    """The world direction of the tool axis ``name`` in a tool rotation ``(3, 3)``."""
    i, sign = axis_index(name)
    return sign * np.asarray(rotation, dtype=float)[:, i]


def tool_rotation(normal: npt.ArrayLike, name: str, reference: npt.ArrayLike) -> np.ndarray:
    """The tool rotation with its axis ``name`` along ``normal``, near ``reference``.

    With ``(i, j, k)`` the cyclic order that starts at the named axis ``i``: column ``i``
    is ``sign * normal``, column ``j`` the reference's column ``j`` made perpendicular to
    it (the x axis ``tool_axis_rotation`` gives), column ``k`` their cross product. For
    ``"z"`` this is ``tool_axis_rotation(normal, reference[:, 0])``.

    Args:
        normal: The direction the tool pushes (normalised here).
        name: The tool axis, one of [`TOOL_AXES`][hybridnn.model.tool_axis.TOOL_AXES].
        reference: A tool rotation ``(3, 3)`` to stay close to (the start's).
    """
    i, sign = axis_index(name)
    j, k = (i + 1) % 3, (i + 2) % 3
    R_ref = np.asarray(reference, dtype=float)
    built = tool_axis_rotation(sign * np.asarray(normal, dtype=float), R_ref[:, j])
    R = np.empty((3, 3))
    R[:, i], R[:, j], R[:, k] = built[:, 2], built[:, 0], built[:, 1]
    return R


def nearest_axis(rotation: npt.ArrayLike, direction: npt.ArrayLike) -> tuple[str, float]:
    """The tool axis closest to ``direction`` in a tool rotation, and the angle to it [rad]."""
    d = np.asarray(direction, dtype=float)
    d = d / max(float(np.linalg.norm(d)), 1e-12)
    cosines = {name: float(axis_of(rotation, name) @ d) for name in TOOL_AXES}
    best = max(cosines, key=lambda n: cosines[n])
    return best, float(np.arccos(np.clip(cosines[best], -1.0, 1.0)))


def joint_behind_tool(robot: RobotModel, q: npt.ArrayLike) -> tuple[int, np.ndarray, np.ndarray]:
    """The joint behind the tool at ``q``: its id, its offset from the tool, the tool's rotation.

    The tool frame's parent joint, or the first one up the chain at least
    [`BEHIND`][hybridnn.model.tool_axis.BEHIND] from the tool (a wrist whose last joint
    sits at the tool); the offset ``joint - tool`` in world axes [m].
    """
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
    tool = data.oMf[robot.frame_id]
    joint = model.frames[robot.frame_id].parentJoint
    while joint > 0 and np.linalg.norm(data.oMi[joint].translation - tool.translation) < BEHIND:
        joint = model.parents[joint]
    return joint, data.oMi[joint].translation - tool.translation, tool.rotation.copy()


def approach_axis(robot: RobotModel, q: npt.ArrayLike) -> tuple[str, float]:
    """The tool axis along which the tool points away from its wrist at ``q``, and the angle.

    The axis nearest the direction from the joint behind the tool to the tool point
    ([`joint_behind_tool`][hybridnn.model.tool_axis.joint_behind_tool]): the axis a tool
    pushes along when it presses with its tip (``"z"`` for the panda's and the ur5's
    flanges, ``"x"`` for the z1's and the kinova's end-effector frames).
    """
    _, offset, rotation = joint_behind_tool(robot, q)
    return nearest_axis(rotation, -offset)
