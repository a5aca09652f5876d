"""The sampled closed loop in C++: the controller and the plant of the core, no Python per step.

Each period (as [`simulate`][hybridnn.simulation.loop.simulate] in sampled mode with an ideal
sensor): the contact at the sample, the controller's
[`step`][hybridnn.control.hybrid.HybridController.step] (its records: the weights' Euler step,
the last command, the force integral, the touch latch), the plant's RK4 steps under the held
torque, the safety limits. One call of the compiled core runs many periods and holds no GIL,
so a real-time thread of one's own can run it while Python does other work; the references
are sampled in Python beforehand (they depend on time alone).

It takes what the core computes: a
[`HybridController`][hybridnn.control.hybrid.HybridController] with its core (planes, a
constant desired rotation, no force filter or normal estimate) and a
[`PinocchioPlant`][hybridnn.simulation.plant.PinocchioPlant] with its own (planes; no sensor
faults, steps or payload; a finite square is taken). [`simulate`][hybridnn.simulation.loop.simulate]
runs through it wherever it applies (the same numbers, to the bit: tested), [`run_compiled`][]
is it alone.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnn._checks import vector
from hybridnn.control.compiled import current_core, own_step, references
from hybridnn.control.hybrid import HybridController
from hybridnn.control.interface import Controller
from hybridnn.exceptions import ConfigurationError
from hybridnn.simulation.collisions import workpiece_breach
from hybridnn.simulation.faults import Faults
from hybridnn.simulation.limits import SafetyLimits, force_breach, step_breach
from hybridnn.simulation.plant import PinocchioPlant, Plant
from hybridnn.simulation.step_log import StepLog

#: Periods per compiled call in `simulate` (a progress bar and Ctrl-C act between calls).
CHUNK = 2000


def unsupported(plant: Plant, controller: Controller) -> str:
    """Why the compiled loop cannot run this plant and controller (empty: it can)."""
    if not isinstance(controller, HybridController) or controller.core is None:
        return "the controller has no compiled core (not built, or not one it computes)"
    if own_step(controller):
        return f"{type(controller).__name__} has a step of its own (Python's loop runs it)"
    if controller.force_filter is not None or controller.orientation_ref is not None:
        return "a force filter or a moving desired rotation (Python's loop runs them)"
    if not isinstance(plant, PinocchioPlant) or plant.compiled() is None:
        return "the plant has no compiled step (a curved surface, a payload, nq != nv)"
    if plant.wrist is not None:  # its readings, zeroing and compensation are Python's
        return "a wrist sensor (Python's loop reads it)"
    if dataclasses.replace(plant.faults, surface_half_size=None, seed=0) != Faults():
        return "plant faults (a sensor's noise, bias, delay or wrench; steps; a payload)"
    if (plant.nq, plant.nv, plant.p) != (controller.nq, controller.nv, controller.p):
        return "the controller's sizes differ from the plant's"
    return ""


class CompiledLoop:
    """One run's loop in the core: the controller reset and started, stepped in chunks.

    Raises:
        ConfigurationError: for a plant or controller it does not take (named).
    """

    def __init__(
        self,
        plant: Plant,
        controller: Controller,
        substeps: int,
        limits: SafetyLimits,
        effort: np.ndarray | None,
        max_force: np.ndarray | None,
    ) -> None:
        """Hand the run's settings to the core; reset the controller as a run does."""
        why = unsupported(plant, controller)
        if why:
            raise ConfigurationError(f"the compiled loop cannot run this: {why}")
        assert isinstance(controller, HybridController) and isinstance(plant, PinocchioPlant)
        self.plant, self.ctrl, self.substeps = plant, controller, int(substeps)
        assert controller.core is not None
        core = current_core(controller, controller.core)  # settings put in since
        self.core, self.compiled = core, plant.compiled()
        controller.reset()
        controller.started(0.0)
        nv, p, lib = plant.nv, plant.p, core.lib
        self.limits = bounds = lib.LoopLimits()  # the run's safety limits, by name
        bounds.max_torque, bounds.max_velocity = limits.max_torque, limits.max_velocity
        bounds.max_weight_norm = limits.max_weight_norm
        bounds.effort = np.zeros(0) if effort is None else effort
        bounds.max_force = np.zeros(0) if max_force is None else max_force
        c, last = controller, controller.limits.last
        self.state = state = lib.LoopState()  # the controller's between periods
        state.armed = c.touch.armed
        integral = c.integral.value.size > 0
        state.integral = c.integral.value if integral else np.zeros(p)
        state.engaged = c.integral.engaged.astype(float) if integral else np.zeros(p)
        state.has_last, state.last = last.size > 0, last if last.size else np.zeros(nv)

    def steps(
        self, q: np.ndarray, v: np.ndarray, start: int, count: int
    ) -> tuple[int, dict[str, np.ndarray], np.ndarray]:
        """Periods ``start .. start + count`` from ``(q, v)`` (overwritten with the end).

        Returns:
            ``(periods made, the log's columns by name, each period's whole time [us])``;
            fewer periods where one broke the safety limits (it is the last logged).
        """
        c = self.ctrl
        refs = references(self.core, c, (start + np.arange(count)) * c.period)
        made, cols, times = self.core.run(
            self.compiled, q, v, self.substeps, refs, self.state, self.limits
        )
        cols["t"], cols["force_desired"] = np.array(refs.t[:made]), np.array(refs.fd[:made])
        cols["x_desired"] = np.array(refs.xd[:made])
        return made, cols, times

    def finish(self) -> None:
        """The controller left as the loop leaves it (its latch, integral, last command)."""
        c, state = self.ctrl, self.state
        c.touch.armed[:] = state.armed
        if c.integral.value.size:
            c.integral.value[:] = state.integral
            c.integral.engaged[:] = np.asarray(state.engaged) != 0.0
        c.limits.record(np.array(state.last))


def compiled_simulation(
    plant: Plant,
    controller: Controller,
    q: np.ndarray,
    v: np.ndarray,
    steps: int,
    substeps: int,
    limits: SafetyLimits,
    effort: np.ndarray | None,
    max_force: np.ndarray | None,
    log_: StepLog,
    bar: Any,
) -> tuple[int, str]:
    """`simulate`'s sampled run through the core: the rows made, why it stopped (or empty)."""
    loop = CompiledLoop(plant, controller, substeps, limits, effort, max_force)
    q, v = q.copy(), v.copy()  # the loop's state, stepped in place (not the caller's start)
    diag_names = ("r", "condition", "damping", "nullspace_error")
    monitored = () if controller.get_state().size == 0 else ("weight_norm_W", "weight_norm_V")
    done, reason = 0, ""
    every = steps if limits.workpiece is None else limits.workpiece.every  # chunks end there
    try:
        while done < steps and not reason:
            count = min(CHUNK, steps - done, every)
            made, cols, _ = loop.steps(q, v, done, count)
            rows = {k: cols[k] for k in ("t", "q", "v", "x", "x_desired", "position", "force")}
            rows.update(force_desired=cols["force_desired"], force_measured=cols["force"])
            rows.update(tau=cols["tau"], saturated=cols["saturated"] != 0.0)
            log_.fill(
                done,
                rows,
                {k: cols[k] for k in diag_names},
                {k: cols[k] for k in monitored},
                cols["step_us"],
            )
            if made < count:  # the last period broke a limit: its reason, as Python's loop says
                k = done + made - 1
                tau, force = cols["tau"][-1], cols["force"][-1]
                reason = step_breach(q, v, "", tau, log_.monitored, limits, effort)
                reason = reason or force_breach(force, max_force, None, k)
                reason = f"t = {cols['t'][-1]:.4f} s: {reason or 'a limit of the compiled loop'}"
            elif bad := workpiece_breach(limits.workpiece, q, done + made - 1):
                reason = f"t = {cols['t'][-1]:.4f} s: {bad}"  # checked between chunks
            done += made
            if bar is not None:
                bar.update(made)
    finally:
        loop.finish()
    return done, reason


@dataclass(frozen=True)
class CompiledRun:
    """A run of the compiled loop.

    Attributes:
        t: Each step's time ``(N,)`` [s].
        q: The configuration at each step ``(N, nq)``.
        v: The velocity ``(N, nv)``.
        tau: The command of each step ``(N, nv)`` [N m].
        force: The measured force ``(N, p)`` [N].
        step_us: Each step's wall time in C++ (controller and plant) ``(N,)`` [us].
        status: ``"ok"``, or ``"failed: ..."``: a safety limit (the run stopped there), a joint
            beyond its URDF limit, a command beyond the URDF's effort.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    force: np.ndarray
    step_us: np.ndarray
    status: str


def _joint_limits(plant: PinocchioPlant, q: np.ndarray) -> str:
    """The first joint beyond its URDF limit, or empty."""
    model = plant.robot.model
    low, high = model.lowerPositionLimit, model.upperPositionLimit
    bounded = np.isfinite(low) & np.isfinite(high) & (high > low)
    beyond = (q[:, bounded] < low[bounded] - 1e-9) | (q[:, bounded] > high[bounded] + 1e-9)
    if not beyond.any():
        return ""
    k, j = np.argwhere(beyond)[0]
    name = plant.robot.joint_names[int(np.flatnonzero(bounded)[j])]
    return f"failed: {name} beyond its limit at step {k}"


def run_compiled(
    plant: PinocchioPlant,
    controller: HybridController,
    duration: float,
    q0: npt.ArrayLike,
    v0: npt.ArrayLike | None = None,
    dt: float | None = None,
    limits: SafetyLimits | None = None,
) -> CompiledRun:
    """The sampled loop of ``duration`` [s] at the controller's period, in one C++ call.

    ``dt``: the plant's RK4 step, a whole fraction of the period (None: the period).
    ``limits``: the run's safety limits (default: [`SafetyLimits`][], the URDF's efforts).
    The controller starts as a run of [`simulate`][hybridnn.simulation.loop.simulate] starts
    it and ends with the loop's weights, force integral, touch latch and last command.

    Raises:
        ConfigurationError: for a plant or controller the compiled loop does not take
            (named), a duration shorter than one period, a ``dt`` that does not divide it.
    """
    steps = int(math.floor(duration / controller.period + 1e-9))
    if steps < 1:
        raise ConfigurationError(f"duration {duration!r} is shorter than one control period")
    substeps = 1 if dt is None else round(controller.period / dt)
    if substeps < 1 or (dt is not None and not math.isclose(substeps * dt, controller.period)):
        raise ConfigurationError(f"dt {dt!r} does not divide the period {controller.period!r}")
    q = vector(q0, plant.nq, "q0").copy()
    v = np.zeros(plant.nv) if v0 is None else vector(v0, plant.nv, "v0").copy()
    effort = plant.robot.effort_bounds()
    loop = CompiledLoop(plant, controller, substeps, limits or SafetyLimits(), effort, None)
    try:
        made, cols, times = loop.steps(q, v, 0, steps)
    finally:
        loop.finish()
    status = "ok" if made == steps else f"failed: a safety limit at step {made - 1}"
    status = _joint_limits(plant, cols["q"]) or status
    return CompiledRun(cols["t"], cols["q"], cols["v"], cols["tau"], cols["force"], times, status)
