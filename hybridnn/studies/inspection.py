"""``hybridnn inspect ARM``: what a scenario needs to know of an arm, before the first run.

The joints with their limits, the frames a tool can be, where the reference posture puts
the tool, and a surface the arm presses comfortably, placed as a real cell is
([`place_cell`][hybridnn.studies.acceptance.place_cell]: a posture away from
singularities, joint limits and heavy gravity, the tool pointing along the surface's
normal, on a table that no link of the arm is inside), as a scenario to start from.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hybridnn.exceptions import ConfigurationError, RobotLoadError
from hybridnn.model.arms import PLANAR_GRAVITY, robots_dir
from hybridnn.model.joints import Joint, JointTable
from hybridnn.model.robot import RobotModel
from hybridnn.model.urdf import load_urdf
from hybridnn.studies.acceptance import (
    GRIPPER_WORDS,
    TOOL_FRAMES,
    Arm,
    CellPlacement,
    cell_scenario,
    place_cell,
    with_tip,
    work_posture,
)

#: The shipped planar arms (``[robot] urdf``).
SHIPPED_ARMS = ("two_link_planar", "three_link_planar")


@dataclass(frozen=True)
class ArmReport:
    """What [`inspect_arm`][] finds.

    Attributes:
        arm: The name or path inspected.
        key: The ``[robot]`` key that loads it: ``name`` or ``urdf``.
        locked: The gripper joints locked (named ``*finger*`` or ``*gripper*``).
        joints: The joints left, one row each, in their own coordinates (kind, range:
            none for a continuous joint, effort, speed).
        frames: Every frame of the arm, by kind (``body``, ``joint``, ``fixed``, ...).
        frame: The tool frame reported.
        task: The task rows a scenario would use.
        reference: The reference posture (a configuration ``q``; its joint positions are
            ``joints.positions(reference)``).
        tool_position: The tool point at the reference posture [m].
        tool_axes: The tool frame's x, y, z axes in the world at the reference posture.
        condition: The condition number of the translational Jacobian there.
        work: A comfortable posture (near the reference), a configuration inside the joint
            ranges, the tool pointing along the surface's normal.
        work_position: The tool point at ``work`` [m]: where the surface is.
        work_axis: The surface's normal at ``work``: a table's (an arm of the acceptance
            grid's) or the direction the tool points there (another URDF's), so the arm
            touches it in that posture, no turn of the wrist needed.
        placed: How the surface was placed (None: a planar arm's, or one not placed).
        tool_offset: The tool point in the frame's axes where the tool's tip is not the
            frame ([`with_tip`][hybridnn.studies.acceptance.with_tip]) [m]; None: the frame.
        unplaced: Why a surface of a spatial arm was not placed (its collision geometry does
            not load, or no posture keeps every link off a table): empty if it was.
    """

    arm: str
    key: str
    locked: tuple[str, ...]
    joints: JointTable
    frames: dict[str, tuple[str, ...]]
    frame: str
    task: str
    reference: np.ndarray
    tool_position: np.ndarray
    tool_axes: np.ndarray
    condition: float
    work: np.ndarray
    work_position: np.ndarray
    work_axis: np.ndarray
    placed: CellPlacement | None = None
    tool_offset: np.ndarray | None = None
    unplaced: str = ""


def _load(arm: str, frame: str | None) -> tuple[RobotModel, str, tuple[str, ...]]:
    """The arm (grippers locked), the key that names it, the joints locked."""
    if arm in SHIPPED_ARMS:
        path = robots_dir() / f"{arm}.urdf"
        robot = RobotModel.from_urdf(path, frame or "tool", "planar", gravity=PLANAR_GRAVITY)
        return robot, "urdf", ()
    # the full model as parsed (its gripper unlocked may move no mass: not a RobotModel)
    if not Path(arm).is_file():  # an example-robot-data name (else: its list of names)
        model = load_urdf("example-robot-data", arm).model
        key = "name"
        load = lambda locked, f: RobotModel.from_example_robot_data(  # noqa: E731
            arm, f, "position", locked_joints=list(locked)
        )
    else:
        model = load_urdf("urdf", str(Path(arm))).model
        key = "urdf"
        load = lambda locked, f: RobotModel.from_urdf(  # noqa: E731
            Path(arm), f, "position", locked_joints=list(locked)
        )
    names = list(model.names)[1:]
    locked = tuple(n for n in names if any(w in n.lower() for w in GRIPPER_WORDS))
    if frame is None:
        last = max(model.getJointId(n) for n in names if n not in locked)
        frame = TOOL_FRAMES.get(arm) or next(
            f.name for f in reversed(model.frames) if f.parentJoint == last
        )
    return with_tip(load(locked, frame)), key, locked


def inspect_arm(arm: str, frame: str | None = None) -> ArmReport:
    """Load ``arm`` (an example-robot-data name, a shipped planar arm or a URDF path).

    Args:
        arm: What to inspect.
        frame: The tool frame (default: the arm's tool, or the last link's frame).

    Raises:
        UnknownRobotError: for a name that is neither an arm nor a file (lists the arms).
        InvalidFrameError: for a frame the arm does not have (lists its frames).
    """
    robot, key, locked = _load(arm, frame)
    frames: dict[str, list[str]] = {}
    for f in robot.full_model.frames:
        kind = str(f.type).rsplit(".", 1)[-1].lower()
        frames.setdefault(kind, []).append(f.name)
    q = robot.reference_configuration
    position, rotation, _ = robot.kinematics(q)
    zero = np.zeros(robot.nv)
    J = robot.task_kinematics(q, zero)[0]
    rows = 2 if robot.task == "planar" else 3
    placed, unplaced = (None, "") if robot.task == "planar" else _placed(robot, key)
    if placed is not None:
        work, work_position, work_axis = placed.q, placed.tool, placed.normal
    else:
        work = q if robot.task == "planar" else work_posture(robot)
        work_position, R, _ = robot.kinematics(work)
        work_axis = R[:, 2]  # a pose task's default tool axis
    return ArmReport(
        arm=arm,
        key=key,
        locked=locked,
        joints=robot.joints,
        frames={k: tuple(v) for k, v in frames.items()},
        frame=robot.frame,
        task=robot.task,
        reference=q.copy(),
        tool_position=position,
        tool_axes=rotation.T.copy(),
        condition=float(np.linalg.cond(J[:rows])),
        work=work,
        work_position=work_position,
        work_axis=np.asarray(work_axis, dtype=float).copy(),
        placed=placed,
        tool_offset=robot.tool_offset.copy() if np.any(robot.tool_offset) else None,
        unplaced=unplaced,
    )


def _placed(robot: RobotModel, key: str) -> tuple[CellPlacement | None, str]:
    """The surface of the report's scenario, placed; or None and why it is not.

    An example-robot-data arm: the acceptance grid's table cell. Another URDF: a plane
    across the tool's axis, where the tool points at its comfortable posture.
    """
    try:
        return place_cell(robot, "table" if key == "name" else None), ""
    except (RobotLoadError, ConfigurationError) as exc:
        return None, str(exc)


def _vec(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.3f}".replace("-0.000", "0.000") for x in v) + "]"


def _limit(x: float | None) -> str:
    return "-" if x is None or not np.isfinite(x) or abs(x) > 1e6 else f"{x:.3g}"


def _joint_row(j: Joint) -> str:
    """One joint's line of the table: its range in its own coordinate, its limits, kind."""
    return (
        f"| {j.name} | {_limit(j.lower)} | {_limit(j.upper)} | {_limit(j.velocity)} | "
        f"{_limit(j.effort)} | {j.kind} [{j.unit}] |"
    )


def _posture(r: ArmReport, q: np.ndarray) -> str:
    """A posture as its joint positions [rad or m], one per joint."""
    return _vec(r.joints.positions(q))


def _outside(r: ArmReport, q: np.ndarray) -> list[str]:
    """The joints of ``q`` beyond their range, each with where it is and its range."""
    positions = r.joints.positions(q)
    beyond = np.nan_to_num(r.joints.excess(positions), nan=-1.0) > 0.0
    return [
        f"{j.name} at {positions[i]:.3g} {j.unit} is outside its range "
        f"{_limit(j.lower)}..{_limit(j.upper)}"
        for i, j in enumerate(r.joints)
        if beyond[i]
    ]


def _configuration_note(r: ArmReport) -> list[str]:
    """For an arm whose ``q`` is not its joint positions: how ``q`` is laid out."""
    turning = [j.name for j in r.joints if j.kind == "continuous"]
    if not turning:
        return []
    return [
        f"continuous joints (no range): {', '.join(turning)}; a configuration q has "
        f"nq = {r.joints.nq} entries for the {r.joints.nv} joints, a continuous joint's "
        "angle as its cosine and sine",
    ]


def report_text(r: ArmReport) -> str:
    """The report as a user reads it, ending with a scenario to start from."""
    lines = [f"# {r.arm}", ""]
    if r.locked:
        lines.append(f"gripper joints locked: {', '.join(r.locked)}")
    lines += [
        "",
        "| joint | lower | upper | velocity | effort [N m] | kind |",
        "|---|---|---|---|---|---|",
    ]
    lines += [_joint_row(j) for j in r.joints]
    lines += ["", *_configuration_note(r)]
    for kind, names in r.frames.items():
        lines.append(f"{kind} frames: {', '.join(names)}")
    lines += [
        "",
        f"tool frame {r.frame!r} at the reference posture (joint positions) "
        f"{_posture(r, r.reference)}:",
        f"  position {_vec(r.tool_position)} m"
        + (
            ""
            if r.tool_offset is None
            else f": the tool's tip (what touches), {_vec(r.tool_offset)} m past the frame "
            "in its axes"
        ),
        f"  axes x {_vec(r.tool_axes[0])}, y {_vec(r.tool_axes[1])}, z {_vec(r.tool_axes[2])}",
        f"  condition number of the translational Jacobian: {r.condition:.3g}"
        + (
            " (singular: stretched out)"
            if not np.isfinite(r.condition) or r.condition > 1e8
            else ""
        ),
    ]
    lines += [f"  the reference posture's {what}" for what in _outside(r, r.reference)]
    if not r.task == "planar" and not np.allclose(r.work, r.reference):
        lines.append(
            "a comfortable posture, the tool along the surface's normal "
            f"{_vec(r.work_axis)} (joint positions): {_posture(r, r.work)}"
        )
    if r.unplaced:
        lines.append(f"its surface is placed at that posture, not checked: {r.unplaced}")
    if r.placed is not None:
        c = r.placed.clearance
        lines.append(
            f"its table, {r.placed.size[0]:g} x {r.placed.size[1]:g} m under the tool point: "
            + (
                "no link checked"
                if c is None
                else f"the nearest link {c.link!r} {100 * c.distance:.3g} cm from it"
            )
        )
    try:
        toml = _toml(_start_scenario(r))
    except ConfigurationError as exc:  # the cell cannot be made: the report says why
        return "\n".join([*lines, "", f"no scenario to start from: {exc}"]) + "\n"
    if r.joints.nq != r.joints.nv:  # the seed is a configuration, not the joints' positions
        toml = toml.replace(
            "\nik_seed = ",
            f"\n# ik_seed is a configuration q ({r.joints.nq} entries: a continuous joint's "
            f"cosine and sine), the joint positions {_posture(r, r.work)}\nik_seed = ",
            1,
        )
    lines += ["", "a scenario to start from:", "", "```toml", toml, "```"]
    return "\n".join(lines) + "\n"


def _start_scenario(r: ArmReport) -> dict[str, Any]:
    """A scenario that builds on this arm.

    The acceptance grid's table cell (a nominal model 30 % light plus the network) where
    the arm is one of its (example-robot-data's, placed; the shipped planar ones), else a
    surface across the tool's axis at the comfortable posture, on the table placed there
    (none where it was not placed).
    """
    if (r.key == "name" and r.placed is not None) or r.arm in SHIPPED_ARMS:
        arm = Arm(r.arm, r.locked, r.frame, planar=r.arm in SHIPPED_ARMS)
        cell = cell_scenario(arm, "table", "nominal 0.7 + nn", duration=2.0, placed=r.placed)
        return {**cell, "name": f"{r.arm}_start"}
    table = (
        {} if r.placed is None else {"size": list(r.placed.size), "center": r.placed.tool.tolist()}
    )
    axis = r.placed.tool_axis if r.placed is not None else None
    return {
        "duration": 2.0,
        "name": f"{Path(r.arm).stem}_start",
        "robot": {
            r.key: r.arm,
            "frame": r.frame,
            "task": "pose",
            **({"tool_axis": axis} if axis is not None else {}),
            **({"tool_offset": r.tool_offset.tolist()} if r.tool_offset is not None else {}),
            "locked_joints": list(r.locked),
            "ik_seed": r.work.tolist(),
        },
        "surface": {
            "point": r.work_position.tolist(),
            "normal": r.work_axis.tolist(),
            "stiffness": 1e4,
            **table,
        },
        "force": {"desired": 5.0},
    }


def _toml(data: dict[str, Any]) -> str:
    """``data`` (top-level keys, then one level of tables) as TOML text."""
    import json

    def value(v: Any) -> str:
        if isinstance(v, float | int) and not isinstance(v, bool):
            return repr(round(v, 4) if isinstance(v, float) else v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return json.dumps(v)

    lines = [f"{k} = {value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for section, table in data.items():
        if isinstance(table, dict):
            lines.append(f"[{section}]")
            lines += [f"{k} = {value(v)}" for k, v in table.items()]
    return "\n".join(lines)


def identify_from_file(path: str | Path) -> str:
    """``hybridnn identify-tool FILE``: a tool's mass and centre of mass from static readings.

    The JSON file names the arm (``"name"``, an example-robot-data arm, or ``"urdf"``, a
    path), the sensor's ``"frame"``, optionally ``"locked_joints"`` and ``"gravity"``, and
    ``"readings"``: a list of ``{"q": [...], "wrench": [fx, fy, fz, tx, ty, tz]}`` taken at
    rest, out of contact, the wrench in the sensor's axes.

    Raises:
        RunFileError: for a file that cannot be read as that.
        ConfigurationError: for too few or too alike postures.
    """
    import json

    from hybridnn.exceptions import RunFileError
    from hybridnn.model.tool import identify_tool

    path = Path(path)
    try:
        spec = json.loads(path.read_text())
        readings = spec["readings"]
        frame = spec["frame"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RunFileError(
            f"{path}: expected JSON with an arm (name or urdf), a frame and readings "
            f"[{{'q': [...], 'wrench': [6 numbers]}}, ...]: {exc}"
        ) from exc
    kw = {"locked_joints": spec.get("locked_joints", [])}
    if "urdf" in spec:
        robot = RobotModel.from_urdf((path.parent / spec["urdf"]).resolve(), frame, "pose", **kw)
    else:
        robot = RobotModel.from_example_robot_data(spec.get("name", ""), frame, "pose", **kw)
    gravity = spec.get("gravity", robot.gravity.tolist())
    rotations = [robot.kinematics(np.asarray(r["q"], dtype=float))[1] for r in readings]
    est = identify_tool(rotations, [r["wrench"] for r in readings], gravity)
    return (
        f"tool below {frame!r} from {len(readings)} postures:\n"
        f"  mass {est.mass:.4g} kg, centre of mass {_vec(est.com)} m (sensor axes)\n"
        f"  sensor offsets: force {_vec(est.force_offset)} N, torque "
        f"{_vec(est.torque_offset)} N m\n"
        f"  residuals: {est.force_residual:.3g} N, {est.torque_residual:.3g} N m RMS\n"
    )
