"""The simulation's per-stage arithmetic, compiled: the planes' contact, the net torque, RK4.

[`PinocchioPlant`][hybridnn.simulation.plant.PinocchioPlant] calls Pinocchio for the tool's
Jacobian and pose and for forward dynamics (ABA), and these kernels for the rest, so
that one RK4 stage is a few calls (compiled with numba where available,
[`hybridnn._jit`][hybridnn._jit]):

- [`plane_contact`][]: each plane unilateral on its own, ``F_i = k_i max(n_i . (x - p_i)
  - offset, 0)`` (Eq. 5), zero off a finite square; the wrench ``sum_i F_i n_i`` plus the
  regularised Coulomb drag ``mu_i F_i v_t / sqrt(|v_t|^2 + s^2)`` of
  [`Friction.surface_drag`][hybridnn.model.friction.Friction.surface_drag];
- [`net_torque`][]: ``tau - J^T f - tau_friction(q')`` (Eq. 1-2, with
  [`Friction.joint_torque`][hybridnn.model.friction.Friction.joint_torque]);
- [`axpy`][], [`rk4_increment`][]: the classical RK4's stage states and increment,
  for the plant's integrator and the closed loop's
  ([`hybridnn.simulation.loop`][hybridnn.simulation.loop]).
"""

from __future__ import annotations

import math

import numpy as np

from hybridnn._jit import kernel, mv
from hybridnn.model.friction import coulomb_drag, joint_friction


@kernel
def plane_contact(
    position: np.ndarray,
    J: np.ndarray,
    v: np.ndarray,
    points: np.ndarray,
    normals: np.ndarray,
    stiffness: np.ndarray,
    mu: np.ndarray,
    offset: float,
    half: float,
    slip_speed: float,
    out: np.ndarray,
) -> None:
    """The planes' forces into ``out[:p]`` and the wrench (force, then zero torque) after.

    Args:
        position: The tool point ``(3,)`` [m].
        J: Its linear Jacobian ``(3, nv)``.
        v: Joint velocity, or empty (no friction drag).
        points: A point of each plane ``(p, 3)``.
        normals: Each plane's unit normal ``(p, 3)``, pointing into the surface.
        stiffness: Each plane's stiffness ``(p,)`` [N/m].
        mu: Each plane's Coulomb coefficient ``(p,)``.
        offset: The surfaces' displacement along their normals [m] (a fault).
        half: Half the side of a finite square surface [m], negative for an infinite one.
        slip_speed: The drag's regularisation speed ``s`` [m/s].
        out: ``(p + 6,)``, written.
    """
    p = normals.shape[0]
    out[:] = 0.0
    xdot = mv(J, v) if v.size > 0 else np.zeros(3)
    for i in range(p):
        n = normals[i]
        d = position - points[i]
        along_n = n @ d
        depth = along_n - offset
        if half >= 0.0:
            along = d - along_n * n
            if np.abs(along).max() > half:  # off the edge of the square surface
                depth = 0.0
        F = stiffness[i] * max(depth, 0.0)
        out[i] = F
        out[p : p + 3] += F * n
        if v.size > 0:
            out[p : p + 3] += coulomb_drag(mu[i], F, xdot, n, slip_speed)


@kernel
def net_torque(
    tau: np.ndarray,
    J: np.ndarray,
    f: np.ndarray,
    v: np.ndarray,
    damping: np.ndarray,
    coulomb: np.ndarray,
    slip_speed: float,
) -> np.ndarray:
    """``tau - J^T f - (b q' + c tanh(q' / s))``, what drives the joints (empty b, c: none)."""
    return tau - (mv(J.T, f) + joint_friction(v, damping, coulomb, slip_speed))


@kernel
def axpy(x: np.ndarray, a: float, y: np.ndarray) -> np.ndarray:
    """``x + a y``: an RK4 stage's trial state."""
    return x + a * y


@kernel
def rk4_increment(
    k1: np.ndarray, k2: np.ndarray, k3: np.ndarray, k4: np.ndarray, h: float
) -> np.ndarray:
    """``h / 6 (k1 + 2 k2 + 2 k3 + k4)``: classical RK4's increment, in NumPy's order."""
    return h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


#: What [`breach`][hybridnn.simulation.kernels.breach] found: nothing, a NaN, a torque beyond
#: the run's bound, a torque beyond a joint's effort limit, a joint too fast.
BREACH_NONE, BREACH_NAN, BREACH_TORQUE, BREACH_EFFORT, BREACH_SPEED = 0, 1, 2, 3, 4


@kernel
def breach(
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    effort: np.ndarray,
    max_torque: float,
    max_velocity: float,
) -> tuple[int, int, float]:
    """The first safety limit a step breaks: ``(code, joint, value)``.

    Codes: ``BREACH_NONE``; ``BREACH_NAN`` a NaN in ``q``, ``q'`` or ``tau``;
    ``BREACH_TORQUE`` ``max|tau| > max_torque`` (value: the largest torque);
    ``BREACH_EFFORT`` ``|tau_j|`` beyond ``effort_j (1 + 1e-9)`` (the joint with the largest
    excess; ``effort`` empty: no effort limits); ``BREACH_SPEED`` ``max|q'| > max_velocity``.
    """
    total = 0.0
    for x in (q, v, tau):
        for i in range(x.size):
            total += x[i]
    if not math.isfinite(total):
        return BREACH_NAN, -1, math.nan
    tau_max = np.abs(tau).max()
    if tau_max > max_torque:
        return BREACH_TORQUE, -1, tau_max
    if effort.size > 0:
        over = np.abs(tau) - effort * (1.0 + 1e-9)
        j = int(over.argmax())
        if over[j] > 0.0:
            return BREACH_EFFORT, j, abs(tau[j])
    v_max = np.abs(v).max()
    if v_max > max_velocity:
        return BREACH_SPEED, -1, v_max
    return BREACH_NONE, -1, 0.0


@kernel
def contact_drive(
    H: np.ndarray,
    J6: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    points: np.ndarray,
    normals: np.ndarray,
    stiffness: np.ndarray,
    mu: np.ndarray,
    offset: float,
    half: float,
    slip_speed: float,
    damping: np.ndarray,
    coulomb: np.ndarray,
    joint_slip_speed: float,
) -> np.ndarray:
    """`plane_contact` then `net_torque` at one RK4 stage, in one call.

    ``H`` is the tool's pose ``(4, 4)``, ``J6`` its frame Jacobian ``(6, nv)`` (world-aligned).
    """
    p = normals.shape[0]
    out = np.empty(p + 6)
    J = J6[:3]
    plane_contact(H[:3, 3], J, v, points, normals, stiffness, mu, offset, half, slip_speed, out)
    return net_torque(tau, J, out[p : p + 3], v, damping, coulomb, joint_slip_speed)


@kernel
def stage_state(
    q: np.ndarray, v: np.ndarray, v_prev: np.ndarray, a_prev: np.ndarray, c: float
) -> np.ndarray:
    """``[q + c v_prev, v + c a_prev]``: an RK4 stage's state on a vector configuration space."""
    n = q.size
    out = np.empty(n + v.size)
    out[:n] = q + c * v_prev
    out[n:] = v + c * a_prev
    return out


@kernel
def rk4_finish(
    q: np.ndarray,
    v: np.ndarray,
    v2: np.ndarray,
    v3: np.ndarray,
    v4: np.ndarray,
    a1: np.ndarray,
    a2: np.ndarray,
    a3: np.ndarray,
    a4: np.ndarray,
    h: float,
) -> np.ndarray:
    """``[q + h/6 (v + 2 v2 + 2 v3 + v4), v + h/6 (a1 + 2 a2 + 2 a3 + a4)]`` (vector space)."""
    n = q.size
    out = np.empty(n + v.size)
    out[:n] = q + rk4_increment(v, v2, v3, v4, h)
    out[n:] = v + rk4_increment(a1, a2, a3, a4, h)
    return out
