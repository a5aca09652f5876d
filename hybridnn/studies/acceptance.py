"""The acceptance grid: every fixed-base arm of example-robot-data, with the defaults.

Each arm with 6 or 7 joints once its gripper is locked presses on planes of several normals
(a table, a wall, a tilted plane through its tool point at a comfortable posture) while its
tool follows a 3 cm circle, at a force its effort limits allow, with only the robot, frame,
surface, force and motion given: the library derives every gain. A cell is placed as a
real one would be ([`place_cell`][]): the arm's posture turned so that its tool points
along the plane's normal, and the table (its size and centre) one that no link of the arm
is inside ([`LinkClearance`][hybridnn.simulation.collisions.LinkClearance]). Each cell
runs with the known model and with a nominal model whose masses are all 30 % low plus the
network, as a 1 kHz digital controller. A cell passes when the run ends ``ok`` with force
RMS <= 1 % of Fd, position RMS <= 1 mm, every torque within the URDF's effort limit and
every joint within its URDF range (each in its own coordinate: a continuous joint has
none). The shipped planar arms are in the grid too, on lines of their plane (a wall, a
floor, a tilted line), sliding 2 cm/s.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnn.control.feasibility import InfeasibleTaskError
from hybridnn.control.tuning import default_rate
from hybridnn.exceptions import ConfigurationError, RobotLoadError
from hybridnn.model.arms import robots_dir
from hybridnn.model.ik import UnreachableStartError, solve_start
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import PlaneSurface
from hybridnn.model.tool_axis import approach_axis, axis_of, tool_rotation
from hybridnn.model.workpiece import TABLE_SIZE, workpiece_of
from hybridnn.scenarios.build import parse_scenario, run_scenario
from hybridnn.scenarios.keys import default_of
from hybridnn.simulation.collisions import Clearance, LinkClearance, collision_model, tip_offset
from hybridnn.simulation.limits import RANGE_TOLERANCE
from hybridnn.simulation.loop import simulate
from hybridnn.simulation.metrics import compute_metrics

#: The surfaces' stiffness [N/m] and the control period of the grid [s] (the default).
STIFFNESS = 1e4
PERIOD = default_of(simulate, "dt")
#: Arms with this many joints (after locking the gripper) are in the grid.
ARM_JOINTS = (6, 7)
#: Tool frames of the arms whose last link is not the tool (else: the last body frame).
TOOL_FRAMES = {
    "bravo7_gripper": "grasping_poing",  # sic, the URDF's name
    "bravo7_no_ee": "contact_point",
    "z1": "gripperStator",
    "kinova": "j2s6s200_end_effector",
    "panda": "panda_hand_tcp",
    "panda_collision": "panda_hand_tcp",
    "talos_arm": "gripper_left_base_link",
    "ur3": "tool0",
    "ur3_gripper": "tool0",
    "ur3_limited": "tool0",
    "ur5": "tool0",
    "ur5_gripper": "tool0",
    "ur5_limited": "tool0",
    "ur10": "tool0",
    "ur10_limited": "tool0",
    "xarm7": "link_eef",
}
#: The planes of the grid, by name.
PLANES = ("table", "wall", "tilted")
#: The compensators of the grid: label -> controller keys.
COMPENSATORS: dict[str, dict[str, Any]] = {
    "known": {"compensator": "known"},
    "nominal 0.7 + nn": {"compensator": "nominal-nn", "mass_scale": 0.7},
    "nn": {"compensator": "nn"},
}
#: The starts of the grid: label -> distance off the surface [m] (0: at rest on it; else
#: an approach from free space at the default approach speed ``lambda Fd / k``).
STARTS: dict[str, float] = {"rest": 0.0, "1 cm": 0.01, "5 cm": 0.05}
#: Pass marks: force RMS as a fraction of Fd, position RMS [m], and the peak force of the
#: whole run as a multiple of Fd, from rest and after an approach from free space.
FORCE_TOLERANCE = 0.01
POSITION_TOLERANCE = 1e-3
PEAK_FROM_REST = 1.2
PEAK_AFTER_APPROACH = 1.5
#: The largest desired force [N], and the share of the effort left beside gravity at the
#: start that it may take.
MAX_FORCE = 10.0
EFFORT_SHARE = 0.25
#: A force the path check finds beyond an effort limit somewhere along the circle is
#: lowered by this factor, at most this many times.
FORCE_STEP, FORCE_TRIES = 0.8, 4
GRIPPER_WORDS = ("finger", "gripper")
#: A reference posture whose position Jacobian is worse conditioned than this, or whose
#: gravity torque takes more than MAX_GRAVITY_SHARE of an effort limit, is replaced by the
#: best of WORK_SAMPLES postures around it (a task is not placed at a singularity, nor
#: where the arm can barely hold itself).
MAX_CONDITION = 30.0
#: ... nor within this share of a joint's range from its limit (the circle keeps it inside).
MIN_LIMIT_MARGIN = 0.15
MAX_GRAVITY_SHARE = 0.6
WORK_SAMPLES = 400
#: A cell's table, its top face centred at the tool point: the sides [m] tried, the
#: library's table first, then smaller ones where a link of the arm is inside the larger
#: (the smallest still holds the circle, 6 cm across from its start, with room).
CELL_TABLES = (TABLE_SIZE, (0.3, 0.3), (0.15, 0.15))
#: What every checked link keeps from a cell's table at its start [m] (the circle and the
#: press move the links a little).
CELL_CLEARANCE = 0.01
#: How many comfortable postures, best first, a cell tries to turn its tool from.
CELL_POSTURES = 12


#: The shipped planar arms of the grid.
PLANAR_ARMS = ("two_link_planar", "three_link_planar")


@dataclass(frozen=True)
class Arm:
    """An arm of the grid: its name, locked joints and tool frame.

    Attributes:
        name: The example-robot-data name, or a shipped planar arm's.
        locked_joints: The gripper's joints.
        frame: The tool frame.
        planar: A shipped planar arm (task ``"planar"``, gravity along -y).
    """

    name: str
    locked_joints: tuple[str, ...]
    frame: str
    planar: bool = False


def planar_arms() -> list[Arm]:
    """The shipped planar arms."""
    return [Arm(name, (), "tool", planar=True) for name in PLANAR_ARMS]


def fixed_base_arms(joints: tuple[int, ...] = ARM_JOINTS) -> list[Arm]:
    """The fixed-base arms of example-robot-data with ``joints`` joints, grippers locked.

    Enumerated from the loader's registry: every robot without a free-flyer base whose
    joints, less those named ``*finger*`` or ``*gripper*``, number 6 or 7 (a dual-arm
    robot or a mobile base has more).
    """
    from example_robot_data import robots_loader

    arms = []
    for name, loader in robots_loader.ROBOTS.items():
        if getattr(loader, "free_flyer", True):
            continue
        try:
            model = loader().robot.model
        except Exception:  # noqa: BLE001, S112 - a loader whose files are missing is skipped
            continue
        names = [model.names[i] for i in range(1, model.njoints)]
        grip = tuple(n for n in names if any(w in n.lower() for w in GRIPPER_WORDS))
        nv = model.nv - sum(model.joints[model.getJointId(g)].nv for g in grip)
        if nv not in joints:
            continue
        last = max(model.getJointId(n) for n in names if n not in grip)
        frame = TOOL_FRAMES.get(name) or next(
            f.name for f in reversed(model.frames) if f.parentJoint == last
        )
        arms.append(Arm(name, grip, frame))
    return arms


def work_postures(robot: RobotModel, count: int = 1) -> list[np.ndarray]:
    """The reference posture, or better ones near it, best first (deterministic).

    Postures within 0.5 rad of the reference in each joint's own coordinate (inside the
    joint ranges; a continuous joint's angle turned, its cosine and sine kept on the unit
    circle) are sampled; they are ranked by their gravity within ``MAX_GRAVITY_SHARE`` of
    each effort limit (or the least gravity share), then being at least
    ``MIN_LIMIT_MARGIN`` of each range from the joint limits (or as far as any), then the
    smallest condition number of the translational Jacobian. The reference comes first
    when it meets every mark (then alone for ``count = 1``).

    Args:
        robot: The arm.
        count: How many postures at most.
    """
    joints = robot.joints
    q_ref = joints.into_range(robot.reference_configuration)
    effort = np.where(robot.effort_limits > 0, robot.effort_limits, np.inf)
    zero = np.zeros(robot.nv)

    def score(q: np.ndarray) -> tuple[float, float, float]:
        share = float(np.max(np.abs(robot.terms(q, zero).G) / effort))
        cond = float(np.linalg.cond(robot.task_kinematics(q, zero)[0][:3]))
        margin = min(joints.margin(joints.positions(q)), MIN_LIMIT_MARGIN)
        return (max(share, MAX_GRAVITY_SHARE), -margin, cond)

    first = [q_ref] if score(q_ref) <= (MAX_GRAVITY_SHARE, -MIN_LIMIT_MARGIN, MAX_CONDITION) else []
    if len(first) >= count:
        return first
    rng = np.random.default_rng(0)
    around = joints.positions(q_ref) + rng.uniform(-0.5, 0.5, (WORK_SAMPLES, robot.nv))
    samples = [joints.configuration(p, q_ref) for p in joints.clip(around)]
    return (first + sorted(samples, key=score))[:count]


def work_posture(robot: RobotModel) -> np.ndarray:
    """The reference posture, or a better one near it: the best of [`work_postures`][]."""
    return work_postures(robot)[0]


@dataclass(frozen=True)
class CellPlacement:
    """Where a cell puts its arm and its table ([`place_cell`][]).

    Attributes:
        q: The posture: the tool point on the plane, the tool pointing along its normal.
        tool: The tool point there [m]: the plane's point and the table's centre.
        normal: The plane's normal, the direction the tool pushes.
        size: The table's sides [m].
        clearance: The link nearest the table at ``q`` (None: no link is checked).
        tool_axis: The tool axis along the normal (``[robot] tool_axis``).
    """

    q: np.ndarray
    tool: np.ndarray
    normal: np.ndarray
    size: tuple[float, float]
    clearance: Clearance | None
    tool_axis: str


def place_cell(
    robot: RobotModel,
    plane: str | None = None,
    *,
    normal: npt.ArrayLike | None = None,
    postures: int = CELL_POSTURES,
) -> CellPlacement:
    """Place a cell as a real one is: the tool along the normal, no link inside the table.

    From each of the arm's best comfortable postures ([`work_postures`][]) in turn: the
    plane through its tool point (its normal the ``plane``'s, [`plane_normal`][], the
    ``normal`` given, or with neither the direction the tool points there), the posture
    turned by inverse kinematics so that the tool points along the normal (the tool axis
    nearest the direction from the joint behind the tool to the tool point,
    [`approach_axis`][hybridnn.model.tool_axis.approach_axis]; its other axes nearest the
    reference posture's, as a scenario takes them; a tool beyond its frame, ``tool_offset``,
    also with its tip moved the tool's length along the normal, the wrist where the frame
    was), then the largest of [`CELL_TABLES`][]
    centred at the tool point whose every checked link keeps [`CELL_CLEARANCE`][]
    ([`LinkClearance`][hybridnn.simulation.collisions.LinkClearance]). The first that fits
    is kept.

    Args:
        robot: The arm (not a planar one).
        plane: One of [`PLANES`][], or None.
        normal: The direction the tool pushes (instead of ``plane``), or None.
        postures: How many comfortable postures to try.

    Raises:
        ConfigurationError: if no posture tried turns its tool onto the normal with every
            link clear of a table (naming the nearest link found).
        RobotLoadError: for an arm whose collision geometry does not load.
    """
    geometry = collision_model(robot)
    axis, _ = approach_axis(robot, robot.reference_configuration)
    nearest: Clearance | None = None
    for q, tool, n in _turned(robot, postures, plane, normal, axis):
        for size in CELL_TABLES:
            table = workpiece_of(PlaneSurface(tool, n, STIFFNESS), size=size, center=tool)
            c = LinkClearance(robot, table, geometry=geometry).nearest(q)
            if c is None or c.distance >= CELL_CLEARANCE:
                return CellPlacement(q, tool, n, (float(size[0]), float(size[1])), c, axis)
            if nearest is None or c.distance > nearest.distance:
                nearest = c
    found = (
        "no posture turns the tool onto it"
        if nearest is None
        else f"the best leaves link {nearest.link!r} {100 * nearest.distance:.3g} cm from "
        f"{nearest.solid}"
    )
    raise ConfigurationError(
        f"{robot.frame!r} cannot press a {plane or 'plane'} from any of its {postures} most "
        f"comfortable postures with its tool along the normal and every link "
        f"{100 * CELL_CLEARANCE:g} cm clear of a table of sides {[s[0] for s in CELL_TABLES]} m: "
        f"{found}",
        param="normal",
    )


def _turned(
    robot: RobotModel,
    postures: int,
    plane: str | None,
    normal: npt.ArrayLike | None,
    axis: str,
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """[`place_cell`][]'s candidates: each comfortable posture turned onto its normal.

    ``(q, tool point, normal)`` for each posture whose tool inverse kinematics turns along
    the normal; a tool beyond its frame (``tool_offset``) also with its tip moved the
    tool's length along the normal, the wrist where the frame was.
    """
    # the tool's other axes as a scenario takes them: nearest the reference posture's
    twist = robot.kinematics(robot.reference_configuration)[1]
    down = np.array([0.0, 0.0, -1.0])
    length = float(np.linalg.norm(robot.tool_offset))
    shifts = (0.0, length) if length > 0.0 else (0.0,)
    for q_work, shift in [(q, d) for q in work_postures(robot, postures) for d in shifts]:
        tool, rotation, _ = robot.kinematics(q_work)
        if normal is not None:
            n = np.asarray(normal, dtype=float)
        elif plane is not None:
            n = plane_normal(plane, tool, down)
        else:  # across the tool's axis: where it points at this posture
            n = axis_of(rotation, axis)
        n = n / np.linalg.norm(n)
        tool = tool + shift * n
        try:
            q = solve_start(robot, tool, tool_rotation(n, axis, twist), seed_configuration=q_work).q
        except UnreachableStartError:
            continue
        yield q, tool, n


def plane_normal(plane: str, tool: np.ndarray, down: np.ndarray) -> np.ndarray:
    """The direction the tool pushes: ``down`` on a table, outward on a wall, 45 deg between.

    Raises:
        ValueError: for an unknown plane.
    """
    out = tool - (tool @ down) * down
    out = out / np.linalg.norm(out) if np.linalg.norm(out) > 1e-6 else np.array([1.0, 0.0, 0.0])
    if plane == "table":
        return down
    if plane == "wall":
        return out
    if plane == "tilted":
        return (down + out) / math.sqrt(2.0)
    raise ValueError(f"unknown plane {plane!r}; valid: {', '.join(PLANES)}")


def with_tip(robot: RobotModel) -> RobotModel:
    """``robot`` with its tool point at the tool's tip, where its frame is not.

    The [`tip_offset`][hybridnn.simulation.collisions.tip_offset] as its ``tool_offset``
    (the kinova's open fingertips, 2.4 mm past its frame; the z1's jaw): a cell presses
    with what touches. The arm itself where the frame is the tip or it has no geometry.
    """
    try:
        offset = tip_offset(robot)
    except RobotLoadError:
        return robot
    return robot if offset is None else robot.with_tool_offset(offset)


def cell_scenario(
    arm: Arm,
    plane: str,
    compensator: str,
    duration: float = 4.0,
    start: str = "rest",
    force: float | None = None,
    placed: CellPlacement | None = None,
) -> dict[str, Any]:
    """The scenario of one cell, as the dict a TOML file would give.

    A fixed-base arm's cell is placed by [`place_cell`][] (or as ``placed`` says, a
    placement of this arm and plane): a pose task, its tool axis along the normal, on a
    table that no link is inside. An approach cell runs longer by the approach's time (the
    gap at ``lambda Fd / k``, the default approach speed), and its errors are taken from a
    second after contact.
    """
    if arm.planar:  # stretched at its reference: the plane at 70 % of the reach
        robot = RobotModel.from_urdf(robots_dir() / f"{arm.name}.urdf", "tool", "planar")
        q = robot.reference_configuration
        tool = 0.7 * robot.kinematics(q)[0]
        normal = plane_normal(plane, tool, np.array([0.0, -1.0, 0.0]))
        spec: dict[str, Any] = {"urdf": arm.name, "frame": arm.frame, "task": "planar"}
        table: dict[str, Any] = {}  # the planar arms have no collision geometry
        tangent = np.array([-normal[1], normal[0], 0.0])
        motion: dict[str, Any] = {
            "type": "line",
            "start": tool[:2].tolist(),
            "direction": tangent[:2].tolist(),
            "speed": 0.02,
        }
    else:
        robot = with_tip(
            RobotModel.from_example_robot_data(
                arm.name, arm.frame, "position", locked_joints=list(arm.locked_joints)
            )
        )
        placed = place_cell(robot, plane) if placed is None else placed
        q, tool, normal = placed.q, placed.tool, placed.normal
        table = {"size": list(placed.size), "center": tool.tolist()}
        spec = {
            "name": arm.name,
            "frame": arm.frame,
            "task": "pose",
            "tool_axis": placed.tool_axis,
            "locked_joints": list(arm.locked_joints),
            "ik_seed": q.tolist(),
        }
        if np.any(robot.tool_offset):
            spec["tool_offset"] = robot.tool_offset.tolist()
        motion = {"type": "circle", "start": tool.tolist(), "radius": 0.03, "period": 4.0}
    J = robot.task_kinematics(q, np.zeros(robot.nv))[0][:3]
    per_newton = np.abs(J.T @ normal[: J.shape[0]])  # joint torque per newton at the tool [N m/N]
    gravity = np.abs(robot.terms(q, np.zeros(robot.nv)).G)
    effort = np.where(robot.effort_limits > 0, robot.effort_limits, np.inf)
    room = (effort - gravity) / np.maximum(per_newton, 1e-9)  # what gravity leaves
    if force is None:
        force = _cell_force(robot, room, gravity, effort)
    n = 2 if arm.planar else 3
    offset = STARTS[start]
    speed = default_rate(PERIOD) * force / STIFFNESS  # lambda Fd / k, the default lambda
    approach = round(offset / speed, 2) if offset else 0.0
    extra = {"faults": {"start_offset": offset}} if offset else {}
    return {
        "name": f"{arm.name} {plane} {compensator} {start}",
        "duration": duration + approach,
        "settle": 1.0 + approach,
        "robot": spec,
        "surface": {
            "point": tool[:n].tolist(),
            "normal": normal[:n].tolist(),
            "stiffness": STIFFNESS,
            **table,
        },
        "force": {"desired": force},
        "motion": motion,
        "controller": dict(COMPENSATORS[compensator]),
        **extra,
    }


def _cell_force(
    robot: RobotModel, room: np.ndarray, gravity: np.ndarray, effort: np.ndarray
) -> float:
    """A cell's force: ``MAX_FORCE``, or ``EFFORT_SHARE`` of what the efforts leave beside gravity.

    Raises:
        ConfigurationError: where gravity alone needs more than a joint's effort at the
            placed posture (no force is left to press with), naming the joint.
    """
    j = int(np.argmin(room))
    if room[j] <= 0.0:
        raise ConfigurationError(
            f"{robot.frame!r} at its placed posture: gravity alone needs {gravity[j]:.3g} N m "
            f"on joint {robot.joint_names[j]!r}, beyond its effort limit {effort[j]:.3g} N m: "
            "no force is left to press with",
            param="force",
        )
    return round(min(MAX_FORCE, EFFORT_SHARE * float(room[j])), 1)


def run_cell(
    arm: Arm, plane: str, compensator: str, duration: float = 4.0, start: str = "rest"
) -> dict[str, Any]:
    """Run one cell; its row: the metrics, the pass mark, or the error that refused it."""
    row: dict[str, Any] = {
        "arm": arm.name,
        "plane": plane,
        "compensator": compensator,
        "start": start,
    }
    force = None
    for _ in range(FORCE_TRIES):
        try:
            data = cell_scenario(arm, plane, compensator, duration, start, force)
            row["force_desired"] = data["force"]["desired"]
            traj = run_scenario(parse_scenario(data, f"{arm.name}/{plane}"))
            break
        except Exception as exc:  # noqa: BLE001 - a refused cell is a row of the table
            row.update(status="refused", reason=str(exc), passed=False)
            if not isinstance(exc.__cause__, InfeasibleTaskError) or " needs " not in str(exc):
                return row
            force = round(FORCE_STEP * row["force_desired"], 1)  # the path needs less
    else:
        return row
    m = compute_metrics(traj)
    fd = row["force_desired"]
    peak_bound = PEAK_FROM_REST if STARTS[start] == 0.0 else PEAK_AFTER_APPROACH
    margin = joint_margin(m)
    passed = (
        m["status"] == "ok"
        and m["force_error_rms"] <= FORCE_TOLERANCE * fd
        and m["position_error_rms"] <= POSITION_TOLERANCE
        and (m["effort_used"] is None or m["effort_used"] <= 1.0 + 1e-9)
        and (margin is None or margin >= -RANGE_TOLERANCE)
        and m["force_peak_ratio"] <= peak_bound
    )
    keys = ("status", "reason", "force_error_rms", "position_error_rms", "force_peak_ratio")
    row.update(
        {k: m[k] for k in keys},
        effort_used=m["effort_used"],
        joint_margin=margin,
        torque_rate_peak=m["torque_rate_peak"],
        wall_time=m["wall_time"],
        passed=bool(passed),
    )
    return row


def joint_margin(metrics: dict[str, Any]) -> float | None:
    """The smallest distance of a run's joints to an end of their ranges [rad or m].

    Negative: a joint went beyond its range; None: no joint has a range (or the run's
    joints are unknown).
    """
    margins = [j["margin"] for j in metrics.get("joint_limits") or () if j["margin"] is not None]
    return min(margins) if margins else None


def grid_markdown(rows: list[dict[str, Any]]) -> str:
    """The grid as a Markdown table."""
    lines = [
        "| arm | plane | compensator | start | Fd [N] | status | force RMS [N] | "
        "position RMS [mm] | peak force / Fd | peak abs(tau) / effort | pass |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        head = f"| {r['arm']} | {r['plane']} | {r['compensator']} | {r.get('start', 'rest')} | "
        if r["status"] == "refused":
            lines.append(
                f"{head}{r.get('force_desired', '')} | refused: {r['reason']} | | | | | no |"
            )
            continue
        used = "-" if r["effort_used"] is None else f"{r['effort_used']:.2f}"
        lines.append(
            f"{head}{r['force_desired']:g} | "
            f"{r['status']} | {r['force_error_rms']:.2g} | "
            f"{1e3 * r['position_error_rms']:.2g} | {r['force_peak_ratio']:.3f} | {used} | "
            f"{'yes' if r['passed'] else 'no'} |"
        )
    return "\n".join(lines) + "\n"
