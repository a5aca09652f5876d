"""The combination matrix: every surface with every sensor, plant, arm and path.

Each capability of the library meets every other here: the surfaces {a plane, two planes
(a table and a fence), a sphere, a cylinder, a height map} x the sensors {the contact
force, a 6-axis wrench at the tool, a wrist sensor with a tool below it} x the plants {the
built-in one, MuJoCo} x the arms {panda, ur5, kinova} x the paths {hold, a path on the
surface}, 180 cells ([`cells`][], enumerated once). A cell is a scenario built from the
robot, frame, surface, force, motion and sensor keys only, plus the placement a real
cell needs (the arm's start posture as ``ik_seed``, a table's size, the wrist sensor's
frame and tool), with every controller setting the library's default, sampled at 1 kHz
([`cell_scenario`][]). It runs through [`run_scenario`][hybridnn.scenarios.build.run_scenario]
([`run_cell`][]).

Every cell either meets the marks, checked on the plant's own contact force (the
trajectory's ``force``, never the sensor's reading ``force_measured``) and on the arm as
the plant moved it ([`cell_marks`][]):

- the force error RMS after ``settle`` within ``FORCE_RMS`` (1 %) of ``Fd``, per direction;
- the peak force of the whole run within ``PEAK`` (1.2) ``Fd``;
- every joint within its URDF range (each in its own coordinate: a continuous joint has
  none), every torque within its URDF effort;
- no link through the workpiece, at every control step: every link but the tool keeps
  out of the solid the scenario built
  ([`LinkClearance`][hybridnn.simulation.collisions.LinkClearance]), and the tool's own
  links are no deeper in it than the tool point (1 mm of slack) but at the tool's tip,
  within 2 cm across its axis
  ([`ToolContact`][hybridnn.simulation.collisions.ToolContact]): where the arm really
  touches is where the contact is modelled (the library refuses or stops what breaks
  either; the marks check every control step, the run every 10 ms);

or is refused by name before it simulates (a library error saying why). A run that says
``ok`` and misses a mark is a bug: its row's status is ``miss`` ([`verdict`][]).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from hybridnn.exceptions import HybridNNError
from hybridnn.model.robot import RobotModel
from hybridnn.scenarios.build import (
    build_scenario,
    parse_scenario,
    run_scenario,
    settle_window,
)
from hybridnn.simulation.collisions import TOOL_RADIUS, LinkClearance, ToolContact, tip_offset
from hybridnn.simulation.limits import RANGE_TOLERANCE
from hybridnn.simulation.metrics import compute_metrics
from hybridnn.simulation.plant import ArmPlant
from hybridnn.simulation.trajectory import Trajectory

#: The axes of the matrix, each value once.
SURFACES = ("plane", "planes", "sphere", "cylinder", "heightmap")
SENSORS = ("force", "wrench", "wrist")
PLANTS = ("pinocchio", "mujoco")
ARMS = ("panda", "ur5", "kinova")
PATHS = ("hold", "path")
#: What each sensor is, for the table.
SENSOR_NAMES = {
    "force": "contact force",
    "wrench": "6-axis wrench",
    "wrist": "wrist, 0.5 kg tool",
}
#: The marks: force error RMS after settling as a share of Fd, and the peak force of the
#: whole run as a multiple of Fd.
FORCE_RMS = 0.01
PEAK = 1.2
#: Each cell's simulated time [s] (the scenario's default ``settle``, 1 s, starts the RMS).
DURATION = 2.0
#: The desired force [N] (on each of two planes) and the surfaces' stiffness [N/m].
FORCE = 10.0
STIFFNESS = 1e4
#: The wrist sensor's tool: its mass [kg] and principal moments [kg m^2].
TOOL_MASS = 0.5
TOOL_INERTIA = (0.001, 0.001, 0.0005)
#: A table's sides [m] (a plate in front of the arm, centred under the path).
TABLE = (0.3, 0.3)
#: Two planes: a bar (its length along the edge, its width) and a fence along its edge
#: (its length, its height, standing half of it above the bar) [m]. The tool's axis lies
#: along the normals' mean, 45 deg into the corner: its wrist hangs beside the bar.
BAR = (0.3, 0.04)
FENCE = (0.3, 0.06)
#: The sphere's and the pipe's radius [m], and where the path starts on the sphere
#: (latitude, longitude [rad]: on the side facing the arm).
SPHERE_RADIUS = 0.15
SPHERE_START = (1.0, math.pi)
PIPE_RADIUS = 0.1
#: The height map: its grid's spacing [m] and points per side, the bump's height and width
#: [m], and how far the bump's top lies from the start along +y [m] (the start on its flank).
CELL = 0.02
GRID = 21
BUMP = (0.02, 0.04)
BUMP_AHEAD = 0.04


@dataclass(frozen=True)
class Arm:
    """An arm of the matrix and the placement a cell needs.

    Attributes:
        name: The example-robot-data name.
        frame: The tool frame.
        work: The tool point at the start [m] (the table's top, the top of a ball or pipe).
        seed: A start posture with the tool pointing down at ``work`` (joint positions
            [rad], one per joint; a continuous joint's angle).
        locked_joints: The gripper's joints.
        tool_axis: The tool axis put along the normal (the one it points along).
        sensor_frame: The wrist sensor's frame (the flange).
        tool_com: The tool's centre of mass in that frame [m] (half way to the tool point).
    """

    name: str
    frame: str
    work: tuple[float, float, float]
    seed: tuple[float, ...]
    locked_joints: tuple[str, ...] = ()
    tool_axis: str = "z"
    sensor_frame: str = ""
    tool_com: tuple[float, float, float] = (0.0, 0.0, 0.0)


#: The arms, placed: postures found by the inverse kinematics with the tool down at the
#: work point (the ur5's the elbow-up posture of its shipped examples).
ARM_PLACEMENT = {
    "panda": Arm(
        "panda",
        "panda_hand_tcp",
        (0.45, 0.0, 0.40),
        (0.0, -0.341, 0.0, -2.246, 0.0, 1.905, 0.785),
        ("panda_finger_joint1", "panda_finger_joint2"),
        sensor_frame="panda_link8",
        tool_com=(0.0, 0.0, 0.05),
    ),
    "ur5": Arm(
        "ur5",
        "tool0",
        (0.40, 0.10, 0.30),
        (0.0, -1.57, 1.57, -1.57, -1.57, 0.0),
        sensor_frame="wrist_3_link",
        tool_com=(0.0, 0.04, 0.0),
    ),
    "kinova": Arm(
        "kinova",
        "j2s6s200_end_effector",
        (0.40, 0.0, 0.20),
        (1.546, 2.755, 4.988, 3.142, 4.049, -0.024),
        tool_axis="x",
        sensor_frame="j2s6s200_link_6",
        tool_com=(0.0, 0.0, -0.08),
    ),
}


@dataclass(frozen=True)
class Cell:
    """One cell of the matrix: a value of each axis."""

    arm: str
    surface: str
    sensor: str
    plant: str
    path: str

    @property
    def label(self) -> str:
        """``arm surface sensor plant path``."""
        return " ".join((self.arm, self.surface, self.sensor, self.plant, self.path))


def cells() -> list[Cell]:
    """Every cell, arm by arm, surface by surface (180)."""
    return [
        Cell(a, s, n, p, m)
        for a in ARMS
        for s in SURFACES
        for n in SENSORS
        for p in PLANTS
        for m in PATHS
    ]


def _robot(arm: Arm) -> RobotModel:
    """The cell's arm: its frame, a pose task, its gripper locked."""
    return RobotModel.from_example_robot_data(
        arm.name, arm.frame, "pose", locked_joints=list(arm.locked_joints)
    )


def _seed(arm: Arm) -> list[float]:
    """The arm's start posture as a configuration ``q`` (a continuous joint's cos, sin)."""
    return _robot(arm).joints.configuration(np.asarray(arm.seed)).tolist()


_SEEDS: dict[str, list[float]] = {}
_TIPS: dict[str, list[float] | None] = {}


def arm_tip(name: str) -> list[float] | None:
    """An arm's ``tool_offset`` to its tool's tip, None where its frame is it (once per process)."""
    if name not in _TIPS:
        offset = tip_offset(_robot(ARM_PLACEMENT[name]))
        _TIPS[name] = None if offset is None else offset.tolist()
    return _TIPS[name]


def arm_seed(name: str) -> list[float]:
    """The ``ik_seed`` of an arm (made once per process)."""
    if name not in _SEEDS:
        _SEEDS[name] = [round(v, 6) for v in _seed(ARM_PLACEMENT[name])]
    return _SEEDS[name]


def _bump(work: np.ndarray) -> tuple[list[list[float]], list[float]]:
    """The height map's heights (a table) and origin: a bump ahead of the start on a flat.

    The grid is centred on the start (one of its points), the flat at the height that
    puts the start on the surface.
    """
    half = CELL * (GRID - 1) / 2
    origin = work[:2] - half
    x = origin[0] + CELL * np.arange(GRID)
    y = origin[1] + CELL * np.arange(GRID)
    X, Y = np.meshgrid(x, y, indexing="ij")
    height, width = BUMP
    top = np.array([work[0], work[1] + BUMP_AHEAD])

    def bump(px: Any, py: Any) -> Any:
        return height * np.exp(-((px - top[0]) ** 2 + (py - top[1]) ** 2) / (2 * width**2))

    flat = work[2] - bump(work[0], work[1])
    heights = flat + bump(X, Y)
    return [[round(float(h), 9) for h in row] for row in heights], origin.tolist()


def _surface(kind: str, work: np.ndarray) -> tuple[dict[str, Any], dict[str, Any], list[float]]:
    """A surface's keys, the path on it, and the force keys, for a start at ``work``.

    Returns:
        ``(surface keys, path keys, desired force)``; the path moves 3-8 cm in the run.
    """
    down = [0.0, 0.0, -1.0]
    base: dict[str, Any] = {"stiffness": STIFFNESS}
    w = work.tolist()
    if kind == "plane":
        surface = {"point": w, "normal": down, "size": list(TABLE)}
        path = {"type": "circle", "radius": 0.03, "period": 3.0}
        return {**base, **surface}, path, [FORCE]
    if kind == "planes":  # a table and a fence on its +y side: the tool in the corner
        surface = {
            "type": "planes",
            "point": w,
            "normal": [down, [0.0, 1.0, 0.0]],
            "size": [list(BAR), list(FENCE)],
        }
        path = {"type": "line", "direction": [1.0, 0.0, 0.0], "speed": 0.03, "length": 0.05}
        return {**base, **surface}, path, [FORCE, FORCE]
    if kind == "sphere":
        lat, lon = SPHERE_START
        out = np.array(
            [math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)]
        )
        center = work - SPHERE_RADIUS * out
        surface = {"type": "sphere", "center": center.tolist(), "radius": SPHERE_RADIUS}
        path = {"type": "surface", "coords": [lat, lon], "coord_rates": [0.0, 0.4]}
        return {**base, **surface}, path, [FORCE]
    if kind == "cylinder":  # a level pipe along y, the start on its top (angle 0)
        axis_point = work - np.array([0.0, 0.0, PIPE_RADIUS])
        surface = {
            "type": "cylinder",
            "point": axis_point.tolist(),
            "axis": [0.0, 1.0, 0.0],
            "radius": PIPE_RADIUS,
        }
        path = {"type": "surface", "coords": [0.0, 0.0], "coord_rates": [0.3, 0.03]}
        return {**base, **surface}, path, [FORCE]
    if kind == "heightmap":
        heights, origin = _bump(work)
        surface = {"type": "heightmap", "heights": heights, "cell": CELL, "origin": origin}
        path = {"type": "surface", "coords": w[:2], "coord_rates": [0.0, 0.04]}
        return {**base, **surface}, path, [FORCE]
    raise ValueError(f"unknown surface {kind!r}; valid: {', '.join(SURFACES)}")


def _sensor(kind: str, arm: Arm) -> dict[str, Any]:
    """The sensor's keys: none (the contact force), the 6-axis wrench, or a wrist sensor."""
    if kind == "force":
        return {}
    if kind == "wrench":
        return {"faults": {"wrench_sensor": True}}
    if kind == "wrist":
        return {
            "sensor": {
                "type": "wrist",
                "frame": arm.sensor_frame,
                "tool_mass": TOOL_MASS,
                "tool_com": list(arm.tool_com),
                "tool_inertia": list(TOOL_INERTIA),
            }
        }
    raise ValueError(f"unknown sensor {kind!r}; valid: {', '.join(SENSORS)}")


def cell_scenario(cell: Cell, duration: float = DURATION) -> dict[str, Any]:
    """The scenario of one cell, as the dict a TOML file would give.

    Only the robot, frame, surface, force, motion and sensor keys (and the plant), with the
    placement: the arm's tool-down start posture (``ik_seed``), the table's size.
    """
    arm = ARM_PLACEMENT[cell.arm]
    work = np.asarray(arm.work, dtype=float)
    surface, path, force = _surface(cell.surface, work)
    motion = {"type": "hold", "start": work.tolist()} if cell.path == "hold" else path
    robot: dict[str, Any] = {
        "name": arm.name,
        "frame": arm.frame,
        "task": "pose",
        "tool_axis": arm.tool_axis,
        "ik_seed": arm_seed(arm.name),
    }
    if arm.locked_joints:
        robot["locked_joints"] = list(arm.locked_joints)
    offset = arm_tip(cell.arm)
    if offset is not None:
        robot["tool_offset"] = offset
    data: dict[str, Any] = {
        "name": cell.label,
        "duration": duration,
        "robot": robot,
        "surface": surface,
        "force": {"desired": force if len(force) > 1 else force[0]},
        "motion": motion,
        "simulation": {"plant": cell.plant},
    }
    data.update(_sensor(cell.sensor, arm))
    return data


# ---------------------------------------------------------------------- the marks


@dataclass(frozen=True)
class Marks:
    """What a run did against the marks (see the module docstring).

    Attributes:
        force_rms: The largest force error RMS after ``window_start``, per direction, as a
            share of that direction's mean desired force (the plant's force).
        peak: The largest force of the whole run over the largest desired force, per
            direction.
        joint_excess: How far the furthest joint went beyond its range [rad or m] (<= 0:
            within; None: no joint has a range).
        joint: That joint.
        effort: The peak ``abs(tau) / effort`` over the joints (None: no effort limits).
        clearance: The least clearance of a checked link (every link but the tool) to the
            workpiece over every control step [m] (None: nothing checked).
        link: That link.
        clearance_time: When [s].
        tool_depth: The most a tool link went deeper into the workpiece than the tool
            point, beside the tool's tip
            ([`ToolContact`][hybridnn.simulation.collisions.ToolContact]) [m] (0: never
            more than [`TOOL_SLACK`][hybridnn.simulation.collisions.TOOL_SLACK]).
        tool_link: That link, ``tool_away`` its distance across the tool axis [m],
            ``tool_time`` when [s].
        measured_gap: The largest ``abs(force_measured - force)`` after ``window_start``
            [N] (what the sensor told the law, against the plant).
    """

    force_rms: float
    peak: float
    joint_excess: float | None
    joint: str
    effort: float | None
    clearance: float | None
    link: str
    clearance_time: float
    measured_gap: float
    tool_depth: float = 0.0
    tool_link: str = ""
    tool_away: float = 0.0
    tool_time: float = 0.0

    def missed(self) -> list[str]:
        """The marks missed, each named with its number (empty: every mark met)."""
        out = []
        if not self.force_rms <= FORCE_RMS:
            out.append(f"force RMS {self.force_rms:.3g} Fd > {FORCE_RMS:g} Fd")
        if not self.peak <= PEAK:
            out.append(f"peak force {self.peak:.3g} Fd > {PEAK:g} Fd")
        if self.joint_excess is not None and self.joint_excess > RANGE_TOLERANCE:
            out.append(f"joint {self.joint!r} {self.joint_excess:.3g} beyond its range")
        if self.effort is not None and self.effort > 1.0 + 1e-9:
            out.append(f"torque {self.effort:.3g} x its effort limit")
        if self.clearance is not None and self.clearance < 0.0:
            out.append(
                f"link {self.link!r} {100 * -self.clearance:.3g} cm inside the workpiece "
                f"at t = {self.clearance_time:.3f} s"
            )
        if self.tool_depth > 0.0:
            out.append(
                f"tool link {self.tool_link!r} {1e3 * self.tool_depth:.3g} mm deeper in the "
                f"workpiece than the tool point, {100 * self.tool_away:.3g} cm across its "
                f"axis (beside its {100 * TOOL_RADIUS:g} cm tip) at t = {self.tool_time:.3f} s"
            )
        return out


def _force_marks(traj: Trajectory, window_start: float) -> tuple[float, float, float]:
    """Force RMS / Fd after the window's start, peak / Fd, and the sensor's largest gap."""
    win = traj.t >= window_start
    force, desired = traj.force, traj.force_desired
    fd_mean = np.maximum(np.mean(np.abs(desired[win]), axis=0), 1e-12)
    rms = np.sqrt(np.mean((force[win] - desired[win]) ** 2, axis=0)) / fd_mean
    peak = force.max(axis=0) / np.maximum(np.abs(desired).max(axis=0), 1e-12)
    gap = np.abs(traj.force_measured[win] - force[win])
    return float(rms.max()), float(peak.max()), float(np.nanmax(gap)) if gap.size else 0.0


def _joint_marks(traj: Trajectory, robot: RobotModel) -> tuple[float | None, str, float | None]:
    """The furthest a joint went beyond its range (and which), and the peak effort share."""
    joints = robot.joints
    worst_joint, joint_excess = "", None
    if joints.bounded.any() and len(traj):
        per_joint = np.full(robot.nv, -np.inf)  # a continuous joint has no range
        b = joints.bounded
        per_joint[b] = joints.excess(joints.unwrapped(traj.q))[:, b].max(axis=0)
        j = int(np.argmax(per_joint))
        worst_joint, joint_excess = joints.names[j], float(per_joint[j])
    effort_limits = robot.effort_bounds()
    effort = None
    if effort_limits is not None and len(traj):
        effort = float(np.max(np.abs(traj.tau) / effort_limits))
    return joint_excess, worst_joint, effort


def _link_marks(
    traj: Trajectory, clearance: LinkClearance | None, tool: ToolContact | None
) -> dict[str, Any]:
    """The least clearance of the checked links, and the tool's links' deepest stray entry."""
    out: dict[str, Any] = {"clearance": None, "link": "", "clearance_time": 0.0}
    for k in range(len(traj) if clearance is not None else 0):
        assert clearance is not None
        c = clearance.nearest(traj.q[k], base=k == 0)
        if c is not None and (out["clearance"] is None or c.distance < out["clearance"]):
            out.update(clearance=c.distance, link=c.link, clearance_time=float(traj.t[k]))
    for k in range(len(traj) if tool is not None else 0):
        assert tool is not None
        d = tool.deepest(traj.q[k])
        if d is not None and d.excess > out.get("tool_depth", 0.0):
            out.update(
                tool_depth=d.excess,
                tool_link=d.link,
                tool_away=d.across,
                tool_time=float(traj.t[k]),
            )
    return out


def cell_marks(
    traj: Trajectory,
    robot: RobotModel,
    clearance: LinkClearance | None,
    window_start: float,
    tool: ToolContact | None = None,
) -> Marks:
    """The marks of a run, from its record and the arm (never from its status).

    Args:
        traj: The run (its ``force`` is the plant's contact force).
        robot: The arm the plant moved (its joint ranges, effort limits).
        clearance: The links' check against the workpiece (None: not checked).
        window_start: When the force RMS starts [s].
        tool: The tool's links against the workpiece (None: not checked).
    """
    rms, peak, gap = _force_marks(traj, window_start)
    joint_excess, joint, effort = _joint_marks(traj, robot)
    links = _link_marks(traj, clearance, tool)
    return Marks(rms, peak, joint_excess, joint, effort, measured_gap=gap, **links)


def verdict(status: str, marks: Marks) -> str:
    """A run's row status: ``ok``, ``miss`` (a bug), or the run's own status.

    ``ok``: the run said ok and met every mark; ``miss``: it said ok and missed one; else
    the status it said (``failed``, ``off-target``: no false ok).
    """
    if status != "ok":
        return status
    return "miss" if marks.missed() else "ok"


# ---------------------------------------------------------------------- running a cell


def _refused(row: dict[str, Any], exc: BaseException, stage: str) -> dict[str, Any]:
    """A refused cell's row: the library's error (``error`` for any other exception)."""
    status = "refused" if isinstance(exc, HybridNNError) else "error"
    row.update(status=status, reason=f"{type(exc).__name__}: {exc}", stage=stage)
    return row


def run_cell(cell: Cell, duration: float = DURATION) -> dict[str, Any]:
    """Build and run one cell; its row (see [`row_markdown`][]).

    Returns:
        The cell's axes, ``status`` (``ok``, ``miss``, ``failed``, ``off-target``,
        ``refused`` or ``error``), ``reason``, the [`Marks`][] and ``missed`` (the marks
        missed), ``stopped`` (the run stopped before its RMS window: the table shows no
        RMS), ``loop`` (``compiled`` or ``python``), ``wall_time`` [s].
    """
    row: dict[str, Any] = asdict(cell)
    wall = time.perf_counter()
    try:
        scenario = parse_scenario(cell_scenario(cell, duration), cell.label)
        built = build_scenario(scenario)
    except Exception as exc:  # noqa: BLE001 - a refused cell is a row of the table
        return _refused(row, exc, "build")
    try:
        traj = run_scenario(scenario, built=built)
    except Exception as exc:  # noqa: BLE001 - a cell that raises is a row (a bug if not ours)
        return _refused(row, exc, "run")
    plant = built.plant
    robot = plant.robot if isinstance(plant, ArmPlant) else built.hybrid.robot
    check, tool = None, None
    if built.workpiece is not None and built.workpiece.solids:
        check = LinkClearance(robot, built.workpiece, period=built.hybrid.period)
        tool = check.contact
    m = compute_metrics(traj)
    window = float(m["window_start"])
    marks = cell_marks(traj, robot, check, window, tool)
    row["stopped"] = window < settle_window(scenario, duration)  # before its window: no RMS
    row.update(
        status=verdict(m["status"], marks),
        run_status=m["status"],
        reason=m["reason"],
        missed=marks.missed(),
        loop=traj.meta.get("loop"),
        simulated=m["simulated"],
        wall_time=time.perf_counter() - wall,
        **asdict(marks),
    )
    return row


# ---------------------------------------------------------------------- the table


def _num(value: float | None, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def row_markdown(r: dict[str, Any]) -> str:
    """One row of the table."""
    head = (
        f"| {r['arm']} | {r['surface']} | {SENSOR_NAMES[r['sensor']]} | {r['plant']} | "
        f"{r['path']} | "
    )
    if r["status"] in ("refused", "error"):
        reason = str(r["reason"]).replace("|", "/").replace("\n", " ")
        return f"{head}{r['status']}: {reason} | | | | | |"
    status = r["status"]
    if status == "miss":
        status = f"**miss**: {'; '.join(r['missed'])}"
    elif status != "ok":
        status = f"{status}: {r['reason']}"
    clearance = "-"
    if r["clearance"] is not None:
        clearance = f"{100 * r['clearance']:.2f} cm ({r['link']})"
    if r.get("tool_depth"):
        clearance += f"; tool: {r['tool_link']} {1e3 * r['tool_depth']:.2g} mm deeper"
    rms = "-" if r.get("stopped") else f"{r['force_rms']:.2e}"  # a window never reached
    return (
        f"{head}{status} | {rms} | {r['peak']:.3f} | {clearance} | "
        f"{_num(r['effort'], '.2f')} | {r['loop']} |"
    )


def table_markdown(rows: list[dict[str, Any]]) -> str:
    """The rows as a Markdown table."""
    lines = [
        "| arm | surface | sensor | plant | path | status | force RMS / Fd | peak / Fd | "
        "least link clearance | peak effort / limit | loop |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [row_markdown(r) for r in rows]
    return "\n".join(lines) + "\n"
