"""The closed loop: ``simulate(plant, controller, ...) -> Trajectory``.

The simulator sees the controller only through [`Controller`][] and
the plant only through [`Plant`][]. Two ways to close the
loop:

- ``mode="sampled"``: the controller steps every ``control_period`` (a multiple of
  ``dt``), its torque is held in between, and it advances its own adaptive state by one
  period, as on a real arm;
- ``mode="continuous"``: the controller is evaluated at every Runge-Kutta stage and its
  adaptive state (the network weights of Eq. 38) is integrated with the plant state, as in
  the paper's simulation; the controller applies the combined RK4 rate itself.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import signal
import time
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from hybridnn._checks import positive, vector
from hybridnn._jit import COMPILED
from hybridnn.control.interface import Controller, ControlOutput, Measurement
from hybridnn.exceptions import ConfigurationError, Interrupted
from hybridnn.simulation.collisions import workpiece_breach
from hybridnn.simulation.compiled_loop import compiled_simulation, unsupported
from hybridnn.simulation.continuous import rk4_closed_loop
from hybridnn.simulation.faults import ControlLink, LinkRun
from hybridnn.simulation.limits import (
    SafetyLimits,
    force_breach,
    joint_range_breach,
    run_joints,
    step_breach,
)
from hybridnn.simulation.plant import Contact, Plant
from hybridnn.simulation.step_log import StepLog
from hybridnn.simulation.trajectory import Trajectory
from hybridnn.simulation.wrist_sensor import WristChannel

log = logging.getLogger(__name__)

Mode = Literal["sampled", "continuous"]
#: The ways to close the loop.
MODES: tuple[str, ...] = ("sampled", "continuous")
#: Callback ``(step, t, q, v, force, output)`` called once per control step.
StepCallback = Callable[[int, float, np.ndarray, np.ndarray, np.ndarray, ControlOutput], None]


def control_step(dt: float, control_period: float | None, mode: str) -> tuple[float, int]:
    """The controller's period and the plant steps in it: the one rule of the control period.

    In ``"sampled"`` mode the controller steps every ``control_period`` (``dt`` if None), a
    whole number of plant steps; in ``"continuous"`` mode it is evaluated in every RK4
    stage and ``control_period`` is not used (the period is ``dt``).

    Raises:
        ConfigurationError: for a step or period that is not positive, a period that is
            not a multiple of ``dt``, or an unknown mode.
    """
    dt = positive(dt, "dt")
    if mode not in MODES:
        raise ConfigurationError(f"unknown mode {mode!r}; valid: {', '.join(MODES)}", param="mode")
    if control_period is None or mode == "continuous":
        return dt, 1
    period = positive(control_period, "control_period")
    substeps = round(period / dt)
    if substeps < 1 or not math.isclose(substeps * dt, period, rel_tol=1e-9):
        raise ConfigurationError(
            f"control_period must be a multiple of dt, got {control_period!r} and {dt!r}",
            param="control_period",
        )
    return period, substeps


def control_steps(duration: float, period: float) -> int:
    """The number of control periods in ``duration``.

    Raises:
        ConfigurationError: for a duration shorter than one control period.
    """
    if not duration >= period * (1.0 - 1e-9):
        raise ConfigurationError(
            f"duration {duration:g} s is shorter than one control period ({period:g} s)",
            param="duration",
        )
    return int(round(duration / period))


def simulate(
    plant: Plant,
    controller: Controller,
    duration: float,
    q0: npt.ArrayLike,
    v0: npt.ArrayLike | None = None,
    *,
    dt: float = 1e-3,
    control_period: float | None = None,
    mode: Mode = "sampled",
    limits: SafetyLimits | None = None,
    link: ControlLink | None = None,
    progress: bool = False,
    callback: StepCallback | None = None,
    meta: dict[str, Any] | None = None,
) -> Trajectory:
    """Run the closed loop from ``(q0, v0)`` for ``duration`` seconds.

    Args:
        plant: The simulated arm and its contact.
        controller: The controller; it is reset first.
        duration: Simulated time [s].
        q0: Initial configuration.
        v0: Initial joint velocity (zero if omitted).
        dt: Integration step [s].
        control_period: Control period [s], a multiple of ``dt``; ``dt`` if omitted.
            Only used in ``"sampled"`` mode.
        mode: ``"sampled"`` or ``"continuous"`` (see the module docstring).
        limits: Safety limits; a run beyond them stops and is marked failed.
        link: The control link's faults (missed and late cycles; ``"sampled"`` mode): a
            missed cycle's command is dropped, and ``max_missed`` in a row stop the run.
        progress: Show a progress bar.
        callback: Called after every control step (for live viewers).
        meta: Extra settings stored in the trajectory.

    Returns:
        The trajectory; ``meta["status"]`` is ``"ok"`` or ``"failed"`` with
        ``meta["reason"]`` (a run that left a limit; a joint that went past its URDF range
        is found after the run, which is not stopped for it).

    Raises:
        ConfigurationError: for a bad duration, step, period or mode, or sizes of the
            controller that differ from the plant's.
        ShapeError: for a wrong shape of ``q0`` or ``v0``.
    """
    duration = positive(duration, "duration")
    period, substeps = control_step(dt, control_period, mode)
    q, v = _check_setup(plant, controller, q0, v0, mode, period)
    limits = limits or SafetyLimits()
    steps = control_steps(duration, period)
    log_ = StepLog(steps)
    status, reason = "ok", ""
    wall = time.perf_counter()
    bar = _progress(steps, progress, meta)
    run = _link_run(link, steps, mode)
    effort, max_force = _bounds(limits)
    at = [-1]  # the period being stepped (for an interruption)
    interrupted = 0
    # a link with no fault at all (every CLI run has one) is no link: the compiled loop takes it
    fast = mode == "sampled" and run is None and callback is None
    fast = fast and not unsupported(plant, controller)
    try:
        if fast:  # the same loop in C++ (compiled_loop)
            steps, reason = compiled_simulation(
                plant, controller, q, v, steps, substeps, limits, effort, max_force, log_, bar
            )
        else:
            steps, reason = _python_periods(
                plant,
                controller,
                _sensor(plant, mode),
                log_,
                q,
                v,
                (period, dt, substeps),
                mode,
                run,
                callback,
                limits,
                (effort, max_force),
                bar,
                at,
            )
        status = "failed" if reason else "ok"
        if reason:
            log.warning("run stopped: %s", reason)
    except KeyboardInterrupt as exc:
        # Keep what was simulated: the caller writes it and reports the interruption.
        k = max(at[0], log_.filled)  # the rows a compiled loop made
        status, reason = "failed", f"interrupted at t = {max(k, 0) * period:.4f} s"
        steps = max(k, 0)
        interrupted = exc.signum if isinstance(exc, Interrupted) else int(signal.SIGINT)
    finally:
        if bar is not None:
            bar.close()
    traj = log_.trajectory(steps, plant.nq, plant.nv, plant.p)
    traj.meta.update(meta or {})
    traj.meta.update(plant.describe())
    status, reason = _range_checked(traj, status, reason)
    traj.meta.update(
        status=status,
        reason=reason,
        duration=duration,
        dt=dt,
        control_period=period,
        mode=mode,
        compensator=controller.name,
        compiled=COMPILED,  # whether the kernels ran compiled (numba) or as Python
        loop="compiled" if fast else "python",  # the periods stepped in C++, or in Python
        wall_time=time.perf_counter() - wall,
        interrupted=interrupted,
        effort_limits=_finite_or_none(effort),
        max_force=None if max_force is None else max_force.tolist(),
        learned=controller.learned(),  # the weights a later run can start from ({}: none)
    )
    return traj


def _range_checked(traj: Trajectory, status: str, reason: str) -> tuple[str, str]:
    """A run that kept its limits while it ran, failed after it for a joint past its range.

    The range is a limit left, as [`compute_metrics`][hybridnn.simulation.metrics.compute_metrics]
    finds it; ``(status, reason)`` as they were otherwise.
    """
    table = run_joints(traj.meta, traj.q.shape[1]) if status == "ok" else None
    beyond = "" if table is None else joint_range_breach(table, traj.t, traj.q)
    if not beyond:
        return status, reason
    log.warning("run failed: %s", beyond)
    return "failed", beyond


def _sensor(plant: Plant, mode: str) -> Any:
    """The plant's fresh sensor for a run; a wrist sensor in sampled mode only."""
    sensor = plant.sensor()
    if isinstance(sensor, WristChannel) and mode != "sampled":
        raise ConfigurationError(
            "a wrist sensor is a sampled device (it filters and zeroes per control step): it "
            "needs mode='sampled'"
        )
    return sensor


def _finite_or_none(values: np.ndarray | None) -> list[float | None] | None:
    """JSON-able limits: None for none, and for an infinite entry."""
    if values is None:
        return None
    return [float(e) if math.isfinite(e) else None for e in values]


def _control_step(
    plant: Plant,
    controller: Controller,
    sensor: Any,
    log_: StepLog,
    k: int,
    t: float,
    q: np.ndarray,
    v: np.ndarray,
    mode: str,
    dt: float,
    substeps: int,
    link: LinkRun | None = None,
) -> tuple[np.ndarray, np.ndarray, ControlOutput, Contact]:
    """One control period: measure, command, record, and move the plant to its end."""
    contact = plant.contact(q, t, v)
    if isinstance(sensor, WristChannel):  # sampled only (_check_setup)
        m = sensor.measure(plant, t, q, v, contact)
        measured, wrench = m.force, m.wrench
    else:
        measured, wrench = sensor(contact.force, contact.wrench)
        m = Measurement(t, q, v, measured, wrench)
    if mode == "sampled":
        t0 = time.perf_counter_ns()
        out = controller.step(m)
        log_.step_time_us[k] = 1e-3 * (time.perf_counter_ns() - t0)  # the controller's share
        if link is not None:  # what the arm applies: a missed command dropped, a late one
            out = dataclasses.replace(out, tau=link.send(k, out.tau))
        if isinstance(sensor, WristChannel):
            sensor.held(out.tau)
        log_.record(k, t, q, v, contact, measured, out, controller)
        q, v = _hold(plant, q, v, out.tau, t, dt, substeps, contact)
        return q, v, out, contact
    out, q_end, v_end = rk4_closed_loop(
        plant, controller, q, v, t, dt, contact, measured - contact.force, wrench
    )
    log_.record(k, t, q, v, contact, measured, out, controller)
    return q_end, v_end, out, contact


def _bounds(limits: SafetyLimits) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The limits' effort and contact-force bounds as arrays (None: none)."""
    effort = None if limits.effort is None else np.asarray(limits.effort, dtype=float)
    max_force = None if limits.max_force is None else np.asarray(limits.max_force, dtype=float)
    return effort, max_force


def _python_periods(
    plant: Plant,
    controller: Controller,
    sensor: Any,
    log_: StepLog,
    q: np.ndarray,
    v: np.ndarray,
    steps_of: tuple[float, float, int],
    mode: str,
    run: LinkRun | None,
    callback: StepCallback | None,
    limits: SafetyLimits,
    bounds: tuple[np.ndarray | None, np.ndarray | None],
    bar: Any,
    at: list[int],
) -> tuple[int, str]:
    """The periods in Python, each recorded and checked: the rows made, why it stopped."""
    (period, dt, substeps), (effort, max_force) = steps_of, bounds
    steps = log_.steps
    tick = max(1, steps // 100)
    for k in range(steps):
        at[0] = k
        t = k * period
        q, v, out, contact = _control_step(
            plant, controller, sensor, log_, k, t, q, v, mode, dt, substeps, run
        )
        if callback is not None:
            callback(k, t, q, v, contact.force, out)
        bad = step_breach(q, v, out.fault, out.tau, log_.monitored, limits, effort)
        bad = bad or force_breach(contact.force, max_force, run, k)
        bad = bad or workpiece_breach(limits.workpiece, q, k)
        if bad:
            return k + 1, f"t = {t:.4f} s: {bad}"
        if bar is not None and (k + 1) % tick == 0:
            bar.update(tick)
    return steps, ""


def _check_setup(
    plant: Plant,
    controller: Controller,
    q0: npt.ArrayLike,
    v0: npt.ArrayLike | None,
    mode: str,
    period: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The start state, checked with the controller against the plant; the controller reset.

    Raises:
        ConfigurationError: for sizes that differ, a sampled-only controller in continuous
            mode, or a controller's period that is not the control period.
        ShapeError: for a wrong shape of ``q0`` or ``v0``.
    """
    sizes = (controller.nq, controller.nv, controller.p)
    if sizes != (plant.nq, plant.nv, plant.p):
        raise ConfigurationError(
            f"controller sizes (nq, nv, p) = {sizes} differ from the plant's "
            f"{(plant.nq, plant.nv, plant.p)}"
        )
    q = vector(q0, plant.nq, "q0")
    v = np.zeros(plant.nv) if v0 is None else vector(v0, plant.nv, "v0")
    if mode == "continuous" and controller.sampled_only:
        raise ConfigurationError(
            f"controller {controller.name!r} keeps a discrete-time state (a force filter or "
            "a torque-rate limit): it needs mode='sampled'"
        )
    controller.reset()
    if mode == "sampled" and not math.isclose(controller.period, period, rel_tol=1e-9):
        raise ConfigurationError(
            f"controller period {controller.period} differs from the control period {period}"
        )
    return q, v


def _hold(
    plant: Plant,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    t: float,
    dt: float,
    substeps: int,
    contact: Contact,
) -> tuple[np.ndarray, np.ndarray]:
    """The plant's steps of one control period, the torque held (zero-order hold)."""
    for i in range(substeps):
        first = contact if i == 0 else None  # the step-start contact, reused
        q, v = plant.step(q, v, tau, t + i * dt, dt, first)
    return q, v


def _link_run(link: ControlLink | None, steps: int, mode: str) -> LinkRun | None:
    """The link's misses over the run, or None (no link, or one that does nothing).

    Raises:
        ConfigurationError: for an active link in continuous time (it has no cycles).
    """
    if link is None or not link.active:
        return None
    if mode != "sampled":
        raise ConfigurationError(
            "missed and late control cycles need mode='sampled'", param="miss_rate"
        )
    return LinkRun(link, steps)


def _progress(steps: int, enabled: bool, meta: dict[str, Any] | None) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    label = (meta or {}).get("case", "simulate")
    return tqdm(total=steps, desc=str(label), unit="step", leave=False)
