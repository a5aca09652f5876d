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
from hybridnn.simulation.kernels import axpy, breach, rk4_increment
from hybridnn.simulation.limits import SafetyLimits
from hybridnn.simulation.plant import Contact, Plant
from hybridnn.simulation.trajectory import Trajectory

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
        progress: Show a progress bar.
        callback: Called after every control step (for live viewers).
        meta: Extra settings stored in the trajectory.

    Returns:
        The trajectory; ``meta["status"]`` is ``"ok"`` or ``"failed"`` with
        ``meta["reason"]``.

    Raises:
        ConfigurationError: for a bad duration, step, period or mode, or sizes of the
            controller that differ from the plant's.
        ShapeError: for a wrong shape of ``q0`` or ``v0``.
    """
    duration = positive(duration, "duration")
    period, substeps = control_step(dt, control_period, mode)
    sizes = (controller.nq, controller.nv, controller.p)
    if sizes != (plant.nq, plant.nv, plant.p):
        raise ConfigurationError(
            f"controller sizes (nq, nv, p) = {sizes} differ from the plant's "
            f"{(plant.nq, plant.nv, plant.p)}"
        )
    q = vector(q0, plant.nq, "q0")
    v = np.zeros(plant.nv) if v0 is None else vector(v0, plant.nv, "v0")
    limits = limits or SafetyLimits()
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

    steps = control_steps(duration, period)
    log_ = _Log(steps)
    status, reason = "ok", ""
    wall = time.perf_counter()
    bar = _progress(steps, progress, meta)
    tick = max(1, steps // 100)
    sensor = plant.sensor()
    effort = None if limits.effort is None else np.asarray(limits.effort, dtype=float)
    max_force = None if limits.max_force is None else np.asarray(limits.max_force, dtype=float)
    k = -1
    interrupted = 0
    try:
        for k in range(steps):
            t = k * period
            contact = plant.contact(q, t, v)
            measured, wrench = sensor(contact.force, contact.wrench)
            if mode == "sampled":
                out = controller.step(Measurement(t, q, v, measured, wrench))
                log_.record(k, t, q, v, contact, measured, out, controller)
                for i in range(substeps):
                    first = contact if i == 0 else None  # the step-start contact, reused
                    q, v = plant.step(q, v, out.tau, t + i * dt, dt, first)
            else:
                q_prev, v_prev = q, v
                out, q, v = _rk4_closed_loop(
                    plant, controller, q, v, t, dt, contact, measured - contact.force, wrench
                )
                log_.record(k, t, q_prev, v_prev, contact, measured, out, controller)
            if callback is not None:
                callback(k, t, q, v, contact.force, out)
            bad = _check(q, v, out, log_.monitored, limits, effort)
            if not bad and max_force is not None and np.any(contact.force > max_force):
                i = int(np.argmax(contact.force - max_force))
                bad = (
                    f"contact force {contact.force[i]:.4g} N beyond its bound {max_force[i]:.4g} N"
                )
            if bad:
                status, reason = "failed", f"t = {t:.4f} s: {bad}"
                log.warning("run stopped: %s", reason)
                steps = k + 1
                break
            if bar is not None and (k + 1) % tick == 0:
                bar.update(tick)
    except KeyboardInterrupt as exc:
        # Keep what was simulated: the caller writes it and reports the interruption.
        status, reason = "failed", f"interrupted at t = {max(k, 0) * period:.4f} s"
        steps = max(k, 0)
        interrupted = exc.signum if isinstance(exc, Interrupted) else int(signal.SIGINT)
    finally:
        if bar is not None:
            bar.close()
    traj = log_.trajectory(steps, plant.nq, plant.nv, plant.p)
    traj.meta.update(meta or {})
    traj.meta.update(plant.describe())
    traj.meta.update(
        status=status,
        reason=reason,
        duration=duration,
        dt=dt,
        control_period=period,
        mode=mode,
        compensator=controller.name,
        compiled=COMPILED,  # whether the kernels ran compiled (numba) or as Python
        wall_time=time.perf_counter() - wall,
        interrupted=interrupted,
        effort_limits=None if effort is None else [e if math.isfinite(e) else None for e in effort],
        max_force=None if max_force is None else max_force.tolist(),
    )
    return traj


def _progress(steps: int, enabled: bool, meta: dict[str, Any] | None) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    label = (meta or {}).get("case", "simulate")
    return tqdm(total=steps, desc=str(label), unit="step", leave=False)


_NO_EFFORT = np.zeros(0)


def _check(
    q: np.ndarray,
    v: np.ndarray,
    out: ControlOutput,
    monitored: dict[str, float],
    limits: SafetyLimits,
    effort: np.ndarray | None,
) -> str:
    code, j, value = breach(
        q,
        v,
        out.tau,
        _NO_EFFORT if effort is None else effort,
        limits.max_torque,
        limits.max_velocity,
    )
    if code == 1:
        return "NaN in the state or the torques"
    if code == 2:
        return f"torque {value:.3g} N m beyond {limits.max_torque:g}"
    if code == 3 and effort is not None:
        return (
            f"torque {value:.4g} N m on joint {limits.joint(j)} beyond its effort limit "
            f"{effort[j]:g} N m"
        )
    if code == 4:
        return f"joint speed {value:.3g} rad/s beyond {limits.max_velocity:g}"
    for name, value in monitored.items():
        if not math.isfinite(value) or value > limits.max_weight_norm:
            return f"{name.replace('_', ' ')} {value:.3g} beyond {limits.max_weight_norm:g}"
    return ""


def _rk4_closed_loop(
    plant: Plant,
    ctrl: Controller,
    q: np.ndarray,
    v: np.ndarray,
    t: float,
    h: float,
    contact: Contact,
    sensor_error: np.ndarray,
    wrench: np.ndarray | None = None,
) -> tuple[ControlOutput, np.ndarray, np.ndarray]:
    """One RK4 step of plant, controller and its adaptive state together (continuous time).

    The controller sees the plant's force at each stage plus ``sensor_error`` (noise and
    bias drawn once per step), and, with a measured ``wrench`` at ``(q, t)``, the stage's
    own wrench plus that one's error; ``contact`` is the plant's contact at ``(q, t)``.
    """
    wrench_error = None if wrench is None or contact.wrench is None else wrench - contact.wrench
    integ = plant.integrate
    x0 = ctrl.get_state()
    adaptive = x0.size > 0

    def stage(
        ts: float, qs: np.ndarray, vs: np.ndarray, c: Contact | None = None
    ) -> tuple[ControlOutput, np.ndarray]:
        c = plant.contact(qs, ts, vs) if c is None else c
        w = None
        if wrench_error is not None and c.wrench is not None:
            w = c.wrench + wrench_error
        out = ctrl.evaluate(Measurement(ts, qs, vs, c.force + sensor_error, w))
        return out, plant.acceleration(qs, vs, out.tau, ts, c)

    def trial(step: float, out: ControlOutput) -> None:
        if adaptive:
            ctrl.set_state(axpy(x0, step, out.state_rate))

    half = 0.5 * h
    out1, a1 = stage(t, q, v, contact)
    v2 = axpy(v, half, a1)
    trial(half, out1)
    out2, a2 = stage(t + half, integ(q, half * v), v2)
    v3 = axpy(v, half, a2)
    trial(half, out2)
    out3, a3 = stage(t + half, integ(q, half * v2), v3)
    v4 = axpy(v, h, a3)
    trial(h, out3)
    out4, a4 = stage(t + h, integ(q, h * v3), v4)
    if adaptive:
        ctrl.set_state(x0)
        k = (out1.state_rate, out2.state_rate, out3.state_rate, out4.state_rate)
        ctrl.advance(rk4_increment(*k, 6.0), h / 6)  # the weighted sum (6 / 6 = 1 exactly)
    q_next = integ(q, rk4_increment(v, v2, v3, v4, h))
    return out1, q_next, v + rk4_increment(a1, a2, a3, a4, h)


class _Log:
    """Preallocated arrays, one row per control step, sized at the first step."""

    def __init__(self, steps: int) -> None:
        self.steps = steps
        self.monitored: dict[str, float] = {}
        self.arrays: dict[str, np.ndarray] = {}
        self.diagnostics: dict[str, np.ndarray] = {}

    def _allocate(
        self,
        q: np.ndarray,
        v: np.ndarray,
        contact: Contact,
        out: ControlOutput,
        diag: dict[str, Any],
        monitored: dict[str, float],
    ) -> None:
        n = self.steps

        def rows(x: Any, dtype: type = float) -> np.ndarray:
            return np.zeros((n, *np.shape(x)), dtype=dtype)

        self.arrays = {
            "t": np.zeros(n),
            "q": rows(q),
            "v": rows(v),
            "x": rows(out.x),
            "x_desired": rows(out.x_desired),
            "position": rows(contact.position),
            "force": rows(contact.force),
            "force_desired": rows(out.force_desired),
            "force_measured": rows(contact.force),
            "tau": rows(out.tau),
            "saturated": rows(False, bool),
        }
        self.diagnostics = {k: rows(x) for k, x in diag.items()}
        self.diagnostics.update({k: np.full(n, np.nan) for k in monitored})

    def record(
        self,
        k: int,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        contact: Contact,
        measured: np.ndarray,
        out: ControlOutput,
        ctrl: Controller,
    ) -> None:
        diag = out.diagnostics()
        self.monitored = ctrl.monitor()
        if not self.arrays:
            self._allocate(q, v, contact, out, diag, self.monitored)
        a = self.arrays
        a["t"][k] = t
        a["q"][k] = q
        a["v"][k] = v
        a["x"][k] = out.x
        a["x_desired"][k] = out.x_desired
        a["position"][k] = contact.position
        a["force"][k] = contact.force
        a["force_desired"][k] = out.force_desired
        a["force_measured"][k] = measured
        a["tau"][k] = out.tau
        a["saturated"][k] = out.saturated
        d = self.diagnostics
        for name, value in diag.items():
            d[name][k] = value
        for name, value in self.monitored.items():
            d[name][k] = value

    def trajectory(self, steps: int, nq: int, nv: int, p: int) -> Trajectory:
        if not self.arrays:  # no step was taken (interrupted at once)
            return Trajectory.empty(nq, nv, p)
        arrays: dict[str, Any] = {k: v[:steps] for k, v in self.arrays.items()}
        return Trajectory(**arrays, diagnostics={k: v[:steps] for k, v in self.diagnostics.items()})
