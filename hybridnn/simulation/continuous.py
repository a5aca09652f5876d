"""The continuous-time closed loop: plant, controller and its adaptive state in one RK4 step.

With the compiled core built, a [`HybridController`][hybridnn.control.hybrid.HybridController]
with its core on a [`PinocchioPlant`][hybridnn.simulation.plant.PinocchioPlant] with its own, an
ideal sensor and a desired rotation that stays put, the whole step is one compiled call (the
same arithmetic, tested equal); otherwise the Python stages below run.
"""

from __future__ import annotations

import numpy as np

from hybridnn.control.compiled import continuous_step, current_core, own_step
from hybridnn.control.hybrid import HybridController
from hybridnn.control.interface import Controller, ControlOutput, Measurement
from hybridnn.simulation.kernels import axpy, rk4_increment
from hybridnn.simulation.plant import Contact, PinocchioPlant, Plant


def compiled_rk4(
    plant: Plant,
    ctrl: Controller,
    q: np.ndarray,
    v: np.ndarray,
    t: float,
    h: float,
    sensor_error: np.ndarray,
    wrench: np.ndarray | None,
) -> tuple[ControlOutput, np.ndarray, np.ndarray] | None:
    """[`rk4_closed_loop`][]'s step by the compiled core, or None where it does not apply."""
    if not isinstance(ctrl, HybridController) or ctrl.core is None or sensor_error.any():
        return None
    if own_step(ctrl):  # a subclass's evaluation: its own stages
        return None
    core = ctrl.core
    compiled = plant.compiled() if isinstance(plant, PinocchioPlant) else None
    if compiled is None or ctrl.orientation_ref is not None:
        return None
    core = current_core(ctrl, core)  # settings, gains or a network put in since
    assert isinstance(plant, PinocchioPlant)
    offsets = np.array([plant.faults.surface_offset(ts) for ts in (t, t + 0.5 * h, t + h)])
    return continuous_step(ctrl, core, compiled, q, v, (t, h), offsets, wrench is not None)


def rk4_closed_loop(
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
    ideal = wrench_error is None or not wrench_error.any()
    compiled = compiled_rk4(plant, ctrl, q, v, t, h, sensor_error, wrench) if ideal else None
    if compiled is not None:
        return compiled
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
