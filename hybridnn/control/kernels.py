"""The hybrid controller's per-step arithmetic, fused into two compiled calls.

[`HybridController.evaluate`][hybridnn.control.hybrid.HybridController.evaluate]
calls Pinocchio for the kinematics (and the model's RNEA), the profiles for the
references, and these two kernels for everything else, so that one step is a handful of
calls instead of some fifty small NumPy operations:

- [`hybrid_reference`][]: ``v_f``, ``v_x`` (Eq. 25-26) and their rates, ``J+``, ``J-``
  (Eq. 9, 11) and their rates, ``qr'``, ``qr''`` (Eq. 24, 48), the soft start, and the
  filtered error ``r = q' - qr'`` (Eq. 49);
- [`hybrid_command`][]: ``tau = J^T Fbar + h_hat - Kd r`` (Eq. 2, 28) within the torque
  and rate limits.

An empty array stands for "none" (no orientation rows, no null-space objective, no
measured wrench, no limit). Compiled with numba where available ([`hybridnn._jit`][hybridnn._jit]).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hybridnn._jit import kernel, mm, mv
from hybridnn.control.decomposition import projection, reference_rates
from hybridnn.control.network_kernels import forward_pass, network_input, tuning_rates
from hybridnn.control.shaping import limit_command
from hybridnn.model.rotations import log_error


@kernel
def _touch_cap(
    vf: np.ndarray,
    vf_dot: np.ndarray,
    K: np.ndarray,
    x: np.ndarray,
    xdot: np.ndarray,
    force: np.ndarray,
    offsets: np.ndarray,
    touch_speed: float,
    braking: float,
    armed: np.ndarray,
) -> None:
    """The approach and the first touch at a bounded speed: ``v_f`` capped in place."""
    nx = x.size
    for i in range(offsets.size):
        k = math.sqrt(K[i, :nx] @ K[i, :nx])
        if force[i] > 0.0:  # loading after the touch: at the touch speed, until released
            if armed[i] == 0.0:
                continue
            cap, cap_dot = k * touch_speed, 0.0
        else:  # free space: brake toward the touch speed over the gap left
            reach = 0.0  # K_i . x, written out: x may be a strided view (a planar task's)
            for j in range(nx):
                reach += K[i, j] * x[j]
            g = max(offsets[i] - reach / k, 0.0)
            if g == 0.0 and armed[i] == 0.0:  # at rest on the surface: no touch to come
                continue
            speed = math.sqrt(touch_speed * touch_speed + 2.0 * braking * g)
            # k d(speed)/dt = k braking g' / speed, with g' = -n . x' = -(K_i . x') / k
            cap = k * speed
            cap_dot = -braking * (K[i, :nx] @ xdot[:nx]) / speed if g > 0.0 else 0.0
        if vf[i] > cap:
            vf[i], vf_dot[i] = cap, cap_dot


class ReferenceGains(NamedTuple):
    """What the reference kernel takes of a controller that stays put from step to step.

    Attributes:
        K: Stiffness ``(p, m)``.
        K_plus: ``K+`` (Eq. 10).
        K_minus: ``K-`` (Eq. 12).
        lam: ``lambda`` [1/s].
        threshold: The damped ``J+``'s threshold
            ([`Damping`][hybridnn.control.decomposition.Damping]).
        max_damping: Its largest damping.
        offsets: ``n_i . x_e,i`` of each plane ``(p,)`` (the surface as the controller
            knows it), or empty: no approach-speed limit (the paper).
        touch_speed: With ``offsets``: the largest normal speed into a plane at contact
            [m/s]. Out of contact ``v_f,i`` is capped at
            ``k_i sqrt(touch_speed^2 + 2 braking g_i)`` (``g_i`` the gap to plane ``i``),
            in contact at ``k_i touch_speed`` while armed (the loading after a touch), and
            ``v_f,i'`` is the cap's rate where it binds: the reference velocity stays
            continuous through the first touch and its acceleration does not step by
            ``lambda`` times the speed.
        braking: The deceleration of that cap's approach [m/s^2].
        ki: ``k_i`` [1/s] of the force integral (with a non-empty ``integral``).
        K_plus_rate: ``d(K+)/dt`` where the normal moves (a curved surface), or empty
            (a plane: ``K`` constant, as the paper has it).
        K_minus_rate: ``d(K-)/dt``, or empty.
    """

    K: np.ndarray
    K_plus: np.ndarray
    K_minus: np.ndarray
    lam: float
    threshold: float
    max_damping: float
    offsets: np.ndarray
    touch_speed: float
    braking: float
    ki: float
    K_plus_rate: np.ndarray
    K_minus_rate: np.ndarray


@kernel
def hybrid_reference(
    J: np.ndarray,
    Jdot: np.ndarray,
    v: np.ndarray,
    x: np.ndarray,
    force: np.ndarray,
    fd_value: np.ndarray,
    fd_rate: np.ndarray,
    fd_accel: np.ndarray,
    xd_value: np.ndarray,
    xd_rate: np.ndarray,
    xd_accel: np.ndarray,
    R: np.ndarray,
    Rd: np.ndarray,
    omega_d: np.ndarray,
    alpha_d: np.ndarray,
    K: np.ndarray,
    K_plus: np.ndarray,
    K_minus: np.ndarray,
    lam: float,
    threshold: float,
    max_damping: float,
    offsets: np.ndarray,
    touch_speed: float,
    braking: float,
    ki: float,
    K_plus_rate: np.ndarray,
    K_minus_rate: np.ndarray,
    qd_dot: np.ndarray,
    qd_ddot: np.ndarray,
    s: float,
    s_dot: float,
    armed: np.ndarray,
    integral: np.ndarray,
    out: np.ndarray,
) -> tuple[float, float, float]:
    """``qr'``, ``qr''``, ``r`` into ``out[:3n]``; returns ``(cond J, damping, |J- (q' - qd')|)``.

    Args:
        J: Task Jacobian ``(m, n)``.
        Jdot: Its rate.
        v: Joint velocity ``q'``.
        x: Tool position ``(nx,)`` (the translational task rows).
        force: Measured force along each direction ``(p,)``; ``F' = K J q'`` where
            positive (Assumption 2), zero out of contact.
        fd_value: ``Fd`` ``(p,)``: with the next two, a
            [`Reference`][hybridnn.control.references.Reference] unpacked.
        fd_rate: ``Fd'``.
        fd_accel: ``Fd''``.
        xd_value: ``xd`` ``(nx,)``: with the next two, the path's reference unpacked.
        xd_rate: ``xd'``.
        xd_accel: ``xd''``.
        R: The tool's rotation ``(3, 3)`` (pose task), or empty (no orientation rows).
        Rd: The desired rotation, or empty: the error is ``e_R = log3(R Rd^T)``, its rate
            ``Jlog3(E) E^T omega``
            ([`orientation_error`][hybridnn.model.rotations.orientation_error]).
        omega_d: The desired rotation's angular velocity (world axes), or empty (a
            constant ``Rd``). With ``E = R Rd^T``, ``E' = [omega - E omega_d] E``, so
            ``e_R' = D (omega - E omega_d)``; the reference is ``E omega_d - lambda e_R``,
            its rate ``omega x (E omega_d) + E alpha_d - lambda D (omega - E omega_d)``.
        alpha_d: Its angular acceleration, or empty.
        K: The stiffness ``(p, m)``: with the next nine, a [`ReferenceGains`][] unpacked
            (its fields, in order: numba types a named tuple at every call, which costs
            more than the arithmetic, so the names live on the caller's side).
        K_plus: ``K+``.
        K_minus: ``K-``.
        lam: ``lambda`` [1/s].
        threshold: The damped ``J+``'s threshold.
        max_damping: Its largest damping.
        offsets: The planes' offsets, or empty (no approach cap).
        touch_speed: The touch speed [m/s].
        braking: The approach's braking [m/s^2].
        ki: The force integral's ``k_i`` [1/s].
        K_plus_rate: ``d(K+)/dt`` (a moving normal), or empty (a plane).
        K_minus_rate: ``d(K-)/dt``, or empty.
        qd_dot: The null-space velocity ``qd'``, or empty (none).
        qd_ddot: Its rate, or empty.
        s: The soft start's ``s``: ``qr' <- s qr'``, ``qr'' <- s qr'' + s' qr'``.
        s_dot: Its rate ``s'``.
        armed: Per plane, 1 while the loading after a touch from free space is capped, 0
            otherwise (the controller arms it in free space and releases it when the
            force first nears ``Fd``; a start at rest on the surface is not capped).
        integral: The force integral ``I`` per direction [N s]
            ([`ForceIntegral`][hybridnn.control.shaping.ForceIntegral]: ``k_i I`` follows
            ``K J r / lambda``, the part of ``v_f / lambda`` the arm did not follow), or empty
            (no integral action, the paper): ``v_f`` less ``lambda k_i I``, after the touch
            cap, so the arm moves as the capped ``v_f`` asks and a steady force error from
            a wrong model or a drag vanishes, in contact or not.
        out: The step's buffer; ``qr'``, ``qr''``, ``r`` fill its first ``3 n`` entries
            (returning arrays would cost more than the arithmetic).
    """
    nx = x.size
    m = J.shape[0]
    xdot = mv(J, v)
    F_dot = mv(K, xdot)
    for i in range(force.size):
        if not force[i] > 0.0:  # out of contact along this direction
            F_dot[i] = 0.0
    vf = fd_rate - lam * (force - fd_value)
    vf_dot = fd_accel - lam * (F_dot - fd_rate)
    _touch_cap(vf, vf_dot, K, x, xdot, force, offsets, touch_speed, braking, armed)
    if integral.size > 0:  # after the cap: the part of v_f the arm did not follow, added back
        vf = vf - lam * ki * integral  # (I steps once a period: no rate between steps)
    vx = np.zeros(m)
    vx_dot = np.zeros(m)
    vx[:nx] = xd_rate - lam * (x - xd_value)
    vx_dot[:nx] = xd_accel - lam * (xdot[:nx] - xd_rate)
    if Rd.size > 0:
        e_R, D = log_error(R, Rd)
        vx[3:] = -lam * e_R
        vx_dot[3:] = -lam * mv(D, xdot[3:])
        if omega_d.size > 0:  # a desired rotation that moves
            w_d = mv(mm(R, Rd.T), omega_d)
            vx[3:] += w_d
            vx_dot[3:] += np.cross(xdot[3:], w_d) + mv(mm(R, Rd.T), alpha_d) + lam * mv(D, w_d)
    Jp, Jm, Jp_dot, Jm_dot, condition, mu = projection(J, Jdot, threshold, max_damping)
    qr_dot, qr_ddot = reference_rates(
        Jp,
        Jm,
        Jp_dot,
        Jm_dot,
        K_plus,
        K_minus,
        K_plus_rate,
        K_minus_rate,
        vf,
        vf_dot,
        vx,
        vx_dot,
        qd_dot,
        qd_ddot,
    )
    if s < 1.0:
        qr_ddot = s * qr_ddot + s_dot * qr_dot
        qr_dot = s * qr_dot
    drift = 0.0
    if J.shape[1] > m:
        w = mv(Jm, v - qd_dot) if qd_dot.size > 0 else mv(Jm, v)
        drift = math.sqrt(w @ w)
    n = v.size
    out[:n] = qr_dot
    out[n : 2 * n] = qr_ddot
    out[2 * n : 3 * n] = v - qr_dot
    return condition, mu, drift


@kernel
def hybrid_command(
    J: np.ndarray,
    h_model: np.ndarray,
    Kd: np.ndarray,
    force: np.ndarray,
    normals: np.ndarray,
    wrench: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    last: np.ndarray,
    max_change: np.ndarray,
    torque_limit: np.ndarray,
    W: np.ndarray,
    V: np.ndarray,
    scale_aug: np.ndarray,
    gamma: np.ndarray,
    fw: float,
    Fw: np.ndarray,
    gv: float,
    Gv: np.ndarray,
    law: int,
    kappa: float,
    out: np.ndarray,
) -> bool:
    """``tau = tau_e + h_hat - Kd r`` (Eq. 28) within the limits; whether it was cut.

    ``h_hat`` is ``h_model`` plus, with weights (``W`` not empty), the network's
    ``Gamma W^T sigma(V^T y)`` at ``y = [1, r, F, q, q']`` (Eq. 23, Sec. 4); its weight
    rates (Eq. 38, zero while the command is cut: anti-windup) follow in ``out``.
    ``tau_e = J^T w`` for a measured wrench ``w`` (its first ``m`` rows), else
    ``J^T sum_i n_i F_i`` (Eq. 2) with the task normals ``(p, m)``.

    Args:
        J: Task Jacobian ``(m, n)``.
        h_model: The model's ``M qr'' + C qr' + G`` (zeros without one).
        Kd: ``Kd`` ``(n, n)``.
        force: Measured force ``(p,)``.
        normals: Task normals ``(p, m)``.
        wrench: Measured wrench ``(6,)``, or empty.
        q: Configuration (the network's input).
        v: Joint velocity (the network's input).
        last: The previous command, or empty: with the next two, a
            [`CommandBounds`][hybridnn.control.shaping.CommandBounds] unpacked.
        max_change: The largest change per period, or empty.
        torque_limit: The torque limit, or empty.
        W: Output weights, or empty (no network): with the next nine, a
            [`NetworkKernel`][hybridnn.control.network_kernels.NetworkKernel] unpacked.
        V: Input weights.
        scale_aug: The input scale with the bias entry, or empty.
        gamma: The output gain, or empty.
        fw: The output layer's rate, a scalar (``Fw`` empty) ...
        Fw: ... or a matrix.
        gv: The input layer's rate, a scalar (``Gv`` empty) ...
        Gv: ... or a matrix.
        law: ``LAW_PAPER``, ``LAW_SIGMA`` or ``LAW_E``.
        kappa: Its leakage gain.
        out: The step's buffer: ``qr'``, ``qr''``, ``r`` in, then ``tau``, ``h_hat`` and
            the weight rates written after them.
    """
    n = v.size
    r = out[2 * n : 3 * n]
    h_hat = h_model.copy()
    rate = out[5 * n :]
    if W.size > 0:
        net, y, sigma_aug = forward_pass(W, V, network_input(r, force, q, v), scale_aug, gamma)
        h_hat += net
        rate[:] = tuning_rates(W, V, y, sigma_aug, r, gamma, fw, Fw, gv, Gv, law, kappa)
    if wrench.size > 0:
        tau_e = mv(J.T, wrench[: J.shape[0]])
    else:
        tau_e = mv(J.T, mv(normals.T, force))
    tau, cut = limit_command(tau_e + h_hat - mv(Kd, r), last, max_change, torque_limit)
    if cut:
        rate[:] = 0.0
    out[3 * n : 4 * n] = tau
    out[4 * n : 5 * n] = h_hat
    return cut
