"""The sampled closed loop in C++: the controller and the plant of the core, no Python per step.

[`run_compiled`][] runs what [`simulate`][hybridnn.simulation.loop.simulate] runs in sampled
mode with an ideal sensor (each period: the contact at the sample, the controller's
[`step`][hybridnn.control.hybrid.HybridController.step], the plant's RK4 steps under the held
torque) as one call of the compiled core, which holds no GIL: a real-time thread of one's own
can run it while Python does other work. The references are sampled in Python beforehand
(they depend on time alone). It takes what the core computes: a
[`HybridController`][hybridnn.control.hybrid.HybridController] with its core (planes, a
constant desired rotation, no force filter or normal estimate) and a
[`PinocchioPlant`][hybridnn.simulation.plant.PinocchioPlant] with its core (planes, no faults
but a finite square and a 6-axis sensor); anything else is refused, named.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hybridnn._checks import vector
from hybridnn.control.compiled import reference_row
from hybridnn.control.hybrid import HybridController
from hybridnn.exceptions import ConfigurationError
from hybridnn.simulation.faults import Faults
from hybridnn.simulation.plant import PinocchioPlant


@dataclass(frozen=True)
class CompiledRun:
    """A run of the compiled loop.

    Attributes:
        t: Each step's time ``(N,)`` [s].
        q: The configuration at each step ``(N, nq)``; ``v`` the velocity.
        v: ``(N, nv)``.
        tau: The command of each step ``(N, nv)`` [N m].
        force: The measured force ``(N, p)`` [N].
        step_us: Each step's wall time in C++ (controller and plant) ``(N,)`` [us].
        status: ``"ok"``, or why it stopped or failed (a non-finite state, a joint beyond
            its limit, a command beyond the URDF's effort).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    force: np.ndarray
    step_us: np.ndarray
    status: str


def _refuse(why: str) -> ConfigurationError:
    return ConfigurationError(f"the compiled loop cannot run this: {why}")


def _check(plant: PinocchioPlant, controller: HybridController) -> None:
    if controller.core is None:
        raise _refuse("the controller has no compiled core (not built, or not one it computes)")
    if controller.force_filter is not None or controller.orientation_ref is not None:
        raise _refuse("a force filter or a moving desired rotation (Python's loop runs them)")
    if plant.compiled() is None:
        raise _refuse("the plant has no compiled step (a curved surface, a payload, nq != nv)")
    bare = dataclasses.replace(plant.faults, surface_half_size=None, wrench_sensor=False, seed=0)
    if bare != Faults():
        raise _refuse("plant faults (noise, bias, delay, steps, payload): use simulate()")
    if (plant.nq, plant.nv, plant.p) != (controller.nq, controller.nv, controller.p):
        raise _refuse("the controller's sizes differ from the plant's")


def _references(controller: HybridController, steps: int) -> np.ndarray:
    """Per step ``t, s, s', Fd, Fd', Fd'', xd, xd', xd''`` (the first step at ``t = 0``)."""
    return np.array([reference_row(controller, k * controller.period) for k in range(steps)])


def _status(plant: PinocchioPlant, made: int, steps: int, q: np.ndarray, tau: np.ndarray) -> str:
    """``"ok"``, or the first limit broken (the joints', the URDF's effort) or the early stop."""
    if made < steps or not np.all(np.isfinite(q)):
        return f"failed: a non-finite state at step {made}"
    model = plant.robot.model
    low, high = model.lowerPositionLimit, model.upperPositionLimit
    bounded = np.isfinite(low) & np.isfinite(high) & (high > low)
    beyond = (q[:, bounded] < low[bounded] - 1e-9) | (q[:, bounded] > high[bounded] + 1e-9)
    if beyond.any():
        k, j = np.argwhere(beyond)[0]
        name = plant.robot.joint_names[int(np.flatnonzero(bounded)[j])]
        return f"failed: {name} beyond its limit at step {k}"
    effort = plant.robot.effort_bounds()
    if effort is not None and np.any(np.abs(tau) > effort * (1 + 1e-9)):
        return "failed: a command beyond the URDF's effort"
    return "ok"


def run_compiled(
    plant: PinocchioPlant,
    controller: HybridController,
    duration: float,
    q0: npt.ArrayLike,
    v0: npt.ArrayLike | None = None,
    dt: float | None = None,
) -> CompiledRun:
    """The sampled loop of ``duration`` [s] at the controller's period, in C++.

    ``dt``: the plant's RK4 step, a whole fraction of the period (None: the period).

    The controller starts as a run of [`simulate`][hybridnn.simulation.loop.simulate] starts
    it (reset, the first step at ``t = 0``) and ends as the run leaves it: its weights, the
    force integral, the touch latch and the last command are the loop's.

    Raises:
            ConfigurationError: for a plant or controller the compiled loop does not take
                (named), or a duration shorter than one period.
    """
    _check(plant, controller)
    steps = int(math.floor(duration / controller.period + 1e-9))
    if steps < 1:
        raise ConfigurationError(f"duration {duration!r} is shorter than one control period")
    substeps = 1 if dt is None else round(controller.period / dt)
    if substeps < 1 or (dt is not None and not math.isclose(substeps * dt, controller.period)):
        raise ConfigurationError(f"dt {dt!r} does not divide the period {controller.period!r}")
    q = vector(q0, plant.nq, "q0").copy()
    v = np.zeros(plant.nv) if v0 is None else vector(v0, plant.nv, "v0").copy()
    controller.reset()
    c, p = controller, plant.p
    last = c.limits.last
    state = np.concatenate(
        [c.touch.armed, np.resize(c.integral.value, p), np.resize(c.integral.engaged, p),
         [float(last.size > 0)], last if last.size else np.zeros(plant.nv)]
    )  # fmt: skip
    refs = _references(controller, steps)
    core, compiled = c.core, plant.compiled()
    assert core is not None and compiled is not None
    core.flag("measured_wrench", plant.faults.wrench_sensor and c.wrench_feedforward)
    made, log, times = core.run(compiled, q, v, substeps, refs, state)
    nq, nv = plant.nq, plant.nv
    c.touch.armed[:] = state[:p]
    if c.integral.value.size:
        c.integral.value[:], c.integral.engaged[:] = state[p : 2 * p], state[2 * p : 3 * p] != 0
    c.limits.record(state[3 * p + 1 :].copy())
    qs, taus = log[:, :nq], log[:, nq + nv : nq + 2 * nv]
    return CompiledRun(
        refs[:made, 0], qs, log[:, nq : nq + nv], taus, log[:, nq + 2 * nv :], times,
        _status(plant, made, steps, qs, taus),
    )  # fmt: skip
