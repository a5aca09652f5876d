"""The plant (true arm + compliant surface) and the closed loop: ``simulate(...) -> Trajectory``.

The plant integrates ``M q'' + C q' + G = tau - J^T Fbar`` (Eq. 1-2) with Pinocchio's
forward dynamics (ABA) and classical fourth-order Runge-Kutta at a fixed step.

Two ways to close the loop:

- ``mode="sampled"``: the controller runs every ``control_period`` (a multiple of
  ``dt``), its torque is held in between, and it advances its weights by one period
  (Euler), as on a real arm;
- ``mode="continuous"``: the controller is evaluated at every Runge-Kutta stage and
  the weights are integrated with the plant state, as in the paper's simulation.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from hybridnn._checks import positive, vector
from hybridnn.model.surface import PlaneSurface
from hybridnn.control.hybrid import ControlOutput, HybridController
from hybridnn.exceptions import ConfigurationError
from hybridnn.simulation.faults import NO_FAULTS, Faults
from hybridnn.model.robot import RobotModel
from hybridnn.simulation.trajectory import Trajectory

log = logging.getLogger(__name__)

Mode = Literal["sampled", "continuous"]
#: Callback ``(step, t, q, v, force, output)`` called once per control step.
StepCallback = Callable[[int, float, np.ndarray, np.ndarray, float, ControlOutput], None]


class Plant:
    """The true arm in contact with a compliant surface, with optional faults.

    Args:
        robot: The true arm.
        surface: The true surface.
        faults: Contact loss, a finite surface, a payload (see :mod:`hybridnn.simulation.faults`).
    """

    def __init__(
        self, robot: RobotModel, surface: PlaneSurface, faults: Faults = NO_FAULTS
    ) -> None:
        self.robot = robot
        self.surface = surface
        self.faults = faults
        self._ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._payload: pin.Model | None = None
        if faults.payload_mass > 0.0:
            # The same arm with a point mass at the tool: its own model and data.
            model = robot.model.copy()
            frame = model.frames[robot.frame_id]
            parent = frame.parentJoint if hasattr(frame, "parentJoint") else frame.parent
            model.inertias[parent] = model.inertias[parent] + pin.Inertia(
                faults.payload_mass, frame.placement.translation, np.zeros((3, 3))
            )
            self._payload = model
            self._payload_data = model.createData()

    def contact(self, q: np.ndarray, t: float = 0.0) -> tuple[float, np.ndarray, np.ndarray]:
        """Force [N], tool position [m] and linear tool Jacobian ``(3, nv)`` at ``q``, ``t``."""
        r = self.robot
        J = pin.computeFrameJacobian(r.model, r.data, q, r.frame_id, self._ref)[:3]
        position = r.data.oMf[r.frame_id].translation.copy()
        s = self.surface
        depth = s.penetration(position) - self.faults.surface_offset(t)
        half = self.faults.surface_half_size
        if half is not None:
            along = position - s.point - (s.normal @ (position - s.point)) * s.normal
            if np.abs(along).max() > half:  # off the edge of the square surface
                depth = 0.0
        return s.stiffness * max(depth, 0.0), position, J

    def acceleration(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t: float = 0.0
    ) -> tuple[np.ndarray, float]:
        """``q''`` under torques ``tau`` and the contact force at time ``t``, and that force."""
        F, _, J = self.contact(q, t)
        return self.acceleration_in_contact(q, v, tau, t, F, J), F

    def acceleration_in_contact(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t: float, F: float, J: np.ndarray
    ) -> np.ndarray:
        """``q''`` for a contact force ``F`` [N] and linear tool Jacobian ``J`` already known."""
        tau_e = J.T @ (self.surface.normal * F)  # Eq. (2), the surface pushes back
        if self._payload is not None and t >= self.faults.payload_time:
            return pin.aba(self._payload, self._payload_data, q, v, tau - tau_e).copy()
        return self.robot.forward_dynamics(q, v, tau - tau_e)


@dataclass(frozen=True)
class SafetyLimits:
    """A run stops (status "failed") when it leaves these bounds.

    Attributes:
        max_torque: Largest allowed torque magnitude [N m].
        max_weight_norm: Largest allowed Frobenius norm of a weight matrix.
        max_velocity: Largest allowed joint speed [rad/s].
    """

    max_torque: float = 1e5
    max_weight_norm: float = 1e6
    max_velocity: float = 1e3


def simulate(
    plant: Plant,
    controller: HybridController,
    duration: float,
    q0: npt.ArrayLike,
    v0: npt.ArrayLike | None = None,
    *,
    dt: float = 1e-3,
    control_period: float | None = None,
    mode: Mode = "continuous",
    limits: SafetyLimits | None = None,
    progress: bool = False,
    callback: StepCallback | None = None,
    meta: dict[str, Any] | None = None,
) -> Trajectory:
    """Run the closed loop from ``(q0, v0)`` for ``duration`` seconds.

    Args:
        plant: The true arm and surface.
        controller: The controller; its weights are reset first.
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
        ConfigurationError: for a bad duration, step, period or mode.
        ShapeError: for a wrong shape of ``q0`` or ``v0``.
    """
    robot = plant.robot
    duration = positive(duration, "duration")
    dt = positive(dt, "dt")
    if mode not in ("sampled", "continuous"):
        raise ConfigurationError(f"unknown mode {mode!r}; valid: sampled, continuous")
    period = (
        dt
        if control_period is None or mode == "continuous"
        else positive(control_period, "control_period")
    )
    substeps = round(period / dt)
    if substeps < 1 or not math.isclose(substeps * dt, period, rel_tol=1e-9):
        raise ConfigurationError(
            f"control_period must be a multiple of dt, got {control_period!r} and {dt!r}"
        )
    q = vector(q0, robot.nq, "q0")
    v = np.zeros(robot.nv) if v0 is None else vector(v0, robot.nv, "v0")
    limits = limits or SafetyLimits()
    if mode == "continuous" and controller.force_filter is not None:
        raise ConfigurationError("a force filter needs mode='sampled' (it runs once per period)")
    controller.reset()
    if mode == "sampled" and not math.isclose(controller.period, period, rel_tol=1e-9):
        raise ConfigurationError(
            f"controller period {controller.period} differs from the control period {period}"
        )

    steps = int(round(duration / period))
    log_ = _Log(steps, robot, controller)
    net = controller.network
    status, reason = "ok", ""
    wall = time.perf_counter()
    bar = _progress(steps, progress, meta)
    tick = max(1, steps // 100)
    sensor = plant.faults.sensor()
    k = -1
    try:
        for k in range(steps):
            t = k * period
            F, position, J = plant.contact(q, t)
            measured = sensor(F)
            if mode == "sampled":
                out = controller._update(t, q, v, np.array([measured]))
                log_.record(k, t, q, v, position, F, measured, out, controller)
                for i in range(substeps):
                    first = (F, J) if i == 0 else None  # the step-start contact, reused
                    q, v = _rk4(plant, q, v, out.tau, t + i * dt, dt, first)
            else:
                q_prev, v_prev = q, v
                out, q, v = _rk4_closed_loop(plant, controller, q, v, t, dt, measured - F)
                log_.record(k, t, q_prev, v_prev, position, F, measured, out, controller)
            if callback is not None:
                callback(k, t, q, v, F, out)
            bad = _check(q, v, out, net, log_.norms, limits)
            if bad:
                status, reason = "failed", f"t = {t:.4f} s: {bad}"
                log.warning("run stopped: %s", reason)
                steps = k + 1
                break
            if bar is not None and (k + 1) % tick == 0:
                bar.update(tick)
    except KeyboardInterrupt:
        # Keep what was simulated: the caller writes it and reports the interruption.
        status, reason = "failed", f"interrupted at t = {max(k, 0) * period:.4f} s"
        steps = max(k, 0)
    finally:
        if bar is not None:
            bar.close()
    traj = log_.trajectory(steps)
    traj.meta.update(meta or {})
    traj.meta.update(
        status=status,
        reason=reason,
        duration=duration,
        dt=dt,
        control_period=period,
        mode=mode,
        compensator=controller.compensator,
        robot=robot.spec() if robot.source is not None else None,
        surface=plant.surface.to_dict(),
        wall_time=time.perf_counter() - wall,
    )
    return traj


def _progress(steps: int, enabled: bool, meta: dict[str, Any] | None) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    label = (meta or {}).get("case", "simulate")
    return tqdm(total=steps, desc=str(label), unit="step", leave=False)


def _check(
    q: np.ndarray,
    v: np.ndarray,
    out: ControlOutput,
    net: Any,
    norms: tuple[float, float],
    limits: SafetyLimits,
) -> str:
    if not math.isfinite(float(q.sum() + v.sum() + out.tau.sum())):
        return "NaN in the state or the torques"
    tau_max = float(np.abs(out.tau).max())
    if tau_max > limits.max_torque:
        return f"torque {tau_max:.3g} N m beyond {limits.max_torque:g}"
    v_max = float(np.abs(v).max())
    if v_max > limits.max_velocity:
        return f"joint speed {v_max:.3g} rad/s beyond {limits.max_velocity:g}"
    if net is not None:
        w = max(norms)
        if not math.isfinite(w) or w > limits.max_weight_norm:
            return f"weight norm {w:.3g} beyond {limits.max_weight_norm:g}"
    return ""


def _rk4(
    plant: Plant,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    t: float,
    h: float,
    contact: tuple[float, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """One RK4 step of the plant under a constant torque.

    ``contact``: the force and linear Jacobian at ``(q, t)`` if already known.
    """
    integ = plant.robot.integrate
    if contact is None:
        a1, _ = plant.acceleration(q, v, tau, t)
    else:
        a1 = plant.acceleration_in_contact(q, v, tau, t, *contact)
    v2 = v + 0.5 * h * a1
    a2, _ = plant.acceleration(integ(q, 0.5 * h * v), v2, tau, t + 0.5 * h)
    v3 = v + 0.5 * h * a2
    a3, _ = plant.acceleration(integ(q, 0.5 * h * v2), v3, tau, t + 0.5 * h)
    v4 = v + h * a3
    a4, _ = plant.acceleration(integ(q, h * v3), v4, tau, t + h)
    q_next = integ(q, h / 6 * (v + 2 * v2 + 2 * v3 + v4))
    return q_next, v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)


def _rk4_closed_loop(
    plant: Plant,
    ctrl: HybridController,
    q: np.ndarray,
    v: np.ndarray,
    t: float,
    h: float,
    sensor_error: float,
) -> tuple[ControlOutput, np.ndarray, np.ndarray]:
    """One RK4 step of plant, controller and weights together (the paper's continuous time).

    The controller sees the plant's force at each stage plus ``sensor_error`` (noise and
    bias drawn once per step).
    """
    integ = plant.robot.integrate
    net = ctrl.network
    W0, V0 = (net.W.copy(), net.V.copy()) if net is not None else (None, None)

    def stage(ts: float, qs: np.ndarray, vs: np.ndarray, W: Any, V: Any):
        if net is not None:
            net.W, net.V = W, V
        F, _, J = plant.contact(qs, ts)  # one kinematic pass for the sensor and the plant
        out = ctrl._evaluate(ts, qs, vs, np.array([F + sensor_error]))
        return out, plant.acceleration_in_contact(qs, vs, out.tau, ts, F, J)

    out1, a1 = stage(t, q, v, W0, V0)

    def w(step: float, out: ControlOutput) -> tuple[Any, Any]:
        if net is None or out.dW is None or out.dV is None:
            return None, None
        return W0 + step * out.dW, V0 + step * out.dV

    v2 = v + 0.5 * h * a1
    out2, a2 = stage(t + 0.5 * h, integ(q, 0.5 * h * v), v2, *w(0.5 * h, out1))
    v3 = v + 0.5 * h * a2
    out3, a3 = stage(t + 0.5 * h, integ(q, 0.5 * h * v2), v3, *w(0.5 * h, out2))
    v4 = v + h * a3
    out4, a4 = stage(t + h, integ(q, h * v3), v4, *w(h, out3))
    if net is not None:
        outs = (out1, out2, out3, out4)
        net.W = W0 + h / 6 * (outs[0].dW + 2 * outs[1].dW + 2 * outs[2].dW + outs[3].dW)
        net.V = V0 + h / 6 * (outs[0].dV + 2 * outs[1].dV + 2 * outs[2].dV + outs[3].dV)
        net.project()
    q_next = integ(q, h / 6 * (v + 2 * v2 + 2 * v3 + v4))
    return out1, q_next, v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)


class _Log:
    """Preallocated arrays, one row per control step."""

    def __init__(self, steps: int, robot: RobotModel, ctrl: HybridController) -> None:
        nx = 2 if robot.task == "planar" else 3
        p = ctrl.surface.p
        self.norms = (0.0, 0.0)
        self.arrays: dict[str, np.ndarray] = {
            "t": np.zeros(steps),
            "q": np.zeros((steps, robot.nq)),
            "v": np.zeros((steps, robot.nv)),
            "x": np.zeros((steps, nx)),
            "x_desired": np.zeros((steps, nx)),
            "position": np.zeros((steps, 3)),
            "force": np.zeros((steps, p)),
            "force_desired": np.zeros((steps, p)),
            "tau": np.zeros((steps, robot.nv)),
            "r": np.zeros((steps, robot.nv)),
            "weight_norm_W": np.full(steps, np.nan),
            "weight_norm_V": np.full(steps, np.nan),
            "condition": np.zeros(steps),
            "damping": np.zeros(steps),
            "nullspace_error": np.zeros(steps),
            "force_measured": np.zeros((steps, p)),
        }

    def record(
        self,
        k: int,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        position: np.ndarray,
        F: float,
        measured: float,
        out: ControlOutput,
        ctrl: HybridController,
    ) -> None:
        a = self.arrays
        a["force_measured"][k] = measured
        a["t"][k] = t
        a["q"][k] = q
        a["v"][k] = v
        a["x"][k] = out.x
        a["x_desired"][k] = out.x_desired
        a["position"][k] = position
        a["force"][k] = F
        a["force_desired"][k] = out.force_desired
        a["tau"][k] = out.tau
        a["r"][k] = out.r
        a["condition"][k] = out.condition
        a["damping"][k] = out.damping
        a["nullspace_error"][k] = out.nullspace_error
        if ctrl.network is not None:
            self.norms = ctrl.network.norms
            a["weight_norm_W"][k], a["weight_norm_V"][k] = self.norms

    def trajectory(self, steps: int) -> Trajectory:
        return Trajectory(**{k: v[:steps] for k, v in self.arrays.items()})
