"""Default gains from the arm and the control period, and the stability check before a run.

The paper's gains (``lambda = 100``, ``Kd = 200 I``) suit its two-link arm, whose inertias
are of order 1 kg m^2. On a wrist of 0.01 kg m^2 the same ``Kd`` makes ``r`` decay at
2e4 1/s, far beyond what a 1 kHz loop can follow. The defaults here are *rates*, turned
into gains by the arm's own inertia at the start, ``M(q0)``, and bounded by the control
period ``T``:

- ``Kd = k M(q0)`` with ``k = KD_RATE / T`` (100 1/s at 1 kHz): by Eq. (50),
  ``M r' = -(C + Kd) r``, so ``r`` decays at ``k`` on every joint, light or heavy, and a
  sampled loop sees the discrete pole ``1 - k T = 0.9``.
- ``lambda = k``: the force and position errors decay at ``lambda`` once ``r`` is small
  (Eq. 25-26); with the ``r`` loop as fast, the cascade ``s^2 + k s + k lambda`` is damped
  at ``zeta = 0.5``. The surface stiffness does not enter: ``F' = K J q'`` cancels it in
  ``qr'``. It enters the check below (the contact mode).
- The network (Eq. 23, 38): output gain ``Gamma = M(q0)``, so that the output layer's
  learning loop ``M r'' = -Gamma Fw |sigma|^2 r`` runs at ``sqrt(Fw |sigma|^2)`` on every
  joint; ``Fw = k_min^2 / (N + 1)`` with ``k_min`` the slowest decay rate of ``r`` (``k``
  with the default ``Kd``), so that this loop, ``r'' + k_min r' + Fw |sigma|^2 r = 0``, is
  damped at ``zeta >= 0.5`` (``|sigma|^2 <= N + 1``);
  ``Gv = 1`` (the input layer's loop grows with ``|W|^2`` from zero and stays slower);
  the force inputs scaled by ``1 / max Fd`` so they reach the sigmoids at the size of the
  joint angles and speeds; zero initial weights (random ones were measured not to help).
- A soft start of ``SOFT_START_PERIODS / k`` seconds (0.2 s at 1 kHz), and a torque-rate
  limit that lets the command cross its effort range in no fewer than
  ``RATE_LIMIT_PERIODS`` control periods (50: 20 times the effort per second at 1 kHz).

[`check_stability`][] estimates, before a run, the fastest closed-loop rates for the
gains, the arm's inertia at ``q0``, the surface stiffness and the steps, and refuses the
settings that cannot be stable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from hybridnn.control.network import HIDDEN_UNITS, Network
from hybridnn.exceptions import ConfigurationError, ShapeError
from hybridnn.model.robot import RobotModel
from hybridnn.model.terms import DynamicsModel

#: ``k T``: the decay of ``r`` per control period.
KD_RATE = 0.1
#: The soft start lasts this many ``1 / k``.
SOFT_START_PERIODS = 20.0
#: The torque-rate limit: the effort range crossed in no fewer control periods.
RATE_LIMIT_PERIODS = 50.0
#: The input layer's learning rate.
INPUT_RATE = 1.0
#: A sampled loop refuses rates with ``rate * period`` at or above this (the discrete pole
#: ``1 - rate T`` turns negative beyond 1 and unstable at 2).
SAMPLED_LIMIT = 1.0
#: The smallest damping ratio of the output layer's learning loop accepted: measured on the
#: paper's arm at 1 kHz, runs at zeta = 0.19 and 0.29 diverged, 0.32 and 0.37 converged.
MIN_LEARNING_DAMPING = 0.3
#: Continuous-time integration refuses ``|rate| * dt`` above this (RK4's region reaches
#: 2.78 on the real axis and 2.83 on the imaginary one).
RK4_LIMIT = 2.5


def default_rate(period: float) -> float:
    """``k = KD_RATE / period`` [1/s]: the decay rate of ``r`` and the default ``lambda``."""
    return KD_RATE / period


@dataclass(frozen=True)
class Defaults:
    """The derived settings of a controller (see the module docstring).

    Attributes:
        rate: ``k`` [1/s].
        kd: ``Kd = k M(q0)`` [N m s/rad].
        lam: ``lambda`` [1/s].
        fw: The output layer's learning rate ``Fw``.
        gv: The input layer's learning rate ``Gv``.
        output_gain: ``Gamma`` of the network's output, ``M(q0)``.
        input_scale: The network's input scale (``1 / max Fd`` on the force entries).
        soft_start: Ramp time of the reference [s].
        torque_rate_limit: [N m/s] per joint, or None without effort limits.
    """

    rate: float
    kd: np.ndarray
    lam: float
    fw: float
    gv: float
    output_gain: np.ndarray
    input_scale: np.ndarray
    soft_start: float
    torque_rate_limit: np.ndarray | None

    def network(self, n_inputs: int, n_outputs: int) -> Network:
        """A network with these learning rates, output gain and input scale, zero weights."""
        return Network(
            n_inputs,
            n_outputs,
            Fw=self.fw,
            Gv=self.gv,
            output_gain=self.output_gain,
            input_scale=self.input_scale,
        )


def derive_defaults(
    M0: np.ndarray,
    period: float,
    *,
    nq: int,
    p: int = 1,
    force_max: float = 0.0,
    hidden: int = HIDDEN_UNITS,
    effort: np.ndarray | None = None,
    nominal_M0: np.ndarray | None = None,
    kd: np.ndarray | None = None,
) -> Defaults:
    """The settings that suit an arm of inertia ``M0`` driven every ``period`` seconds.

    Args:
        M0: The arm's joint-space inertia at the start ``(nv, nv)``.
        period: Control period [s] (the integration step in continuous time).
        nq: Configuration size (the network's input holds ``r, F, q, q'``).
        p: Number of force directions.
        force_max: Largest desired force [N] (0: the force inputs are not scaled).
        hidden: The network's hidden units ``N``.
        effort: The URDF's effort limits [N m] (None: no torque-rate limit).
        nominal_M0: The nominal model's inertia, the network's output gain where the
            controller has one (the true inertia is unknown then).
        kd: A ``Kd`` given by the user (the learning rate follows its slowest rate).
    """
    k = default_rate(period)
    slowest = k if kd is None else float(scipy.linalg.eigh(kd, M0, eigvals_only=True)[0])
    nv = M0.shape[0]
    scale = np.ones(2 * nv + nq + p)
    if force_max > 0.0:
        scale[nv : nv + p] = 1.0 / force_max  # y = [r, F, q, q']
    rate_limit = None if effort is None else effort / (RATE_LIMIT_PERIODS * period)
    return Defaults(
        rate=k,
        kd=k * M0 if kd is None else kd,
        lam=k,
        fw=slowest * slowest / (hidden + 1),
        gv=INPUT_RATE,
        output_gain=M0 if nominal_M0 is None else nominal_M0,
        input_scale=scale,
        soft_start=SOFT_START_PERIODS / k,
        torque_rate_limit=rate_limit,
    )


def arm_defaults(
    robot: RobotModel,
    posture: np.ndarray,
    period: float,
    *,
    p: int,
    force_max: float,
    nominal: DynamicsModel | None = None,
    kd: np.ndarray | None = None,
    hidden: int = HIDDEN_UNITS,
) -> Defaults:
    """[`derive_defaults`][] for an arm at a posture (a controller's and a scenario's call).

    Both make this one call, so both derive the same settings.

    Args:
        robot: The controller's model of the arm (its efforts give the rate limit).
        posture: Where ``M(q0)`` is taken: the controller's rest posture (its start).
        period: Control period [s].
        p: Number of force directions.
        force_max: Largest desired force [N].
        nominal: A nominal model whose inertia is the network's output gain, or None.
        kd: A ``Kd`` given by the user, or None.
        hidden: The network's hidden units.
    """
    rest = np.zeros(robot.nv)
    return derive_defaults(
        robot.terms(posture, rest).M,
        period,
        nq=robot.nq,
        p=p,
        force_max=force_max,
        hidden=hidden,
        effort=robot.effort_bounds(),
        nominal_M0=None if nominal is None else nominal.terms(posture, rest).M,
        kd=kd,
    )


def checked_network(
    network: Network, n_inputs: int, n_outputs: int, start: np.ndarray | None
) -> Network:
    """``network``, its sizes checked, started at the output ``start`` [N m] if given.

    Raises:
        ShapeError: for a network with other input or output sizes.
    """
    if network.n_inputs != n_inputs or network.n_outputs != n_outputs:
        raise ShapeError(
            f"network must have {n_inputs} inputs and {n_outputs} outputs, got "
            f"{network.n_inputs} and {network.n_outputs}"
        )
    if start is not None:
        network.start_at(start)
    return network


@dataclass(frozen=True)
class Loop:
    """What [`check_stability`][] needs of a controller and its run.

    Attributes:
        M0: The arm's (true) inertia at the start ``(nv, nv)``.
        kd: ``Kd`` ``(nv, nv)``.
        lam: ``lambda`` [1/s].
        period: Control period [s] (None in continuous time).
        dt: Integration step [s].
        normal_row: ``n^T J`` at ``q0``: the tool's speed into the surface per joint speed.
        stiffness: The surface stiffness [N/m].
        fw: The largest eigenvalue of ``Fw`` (None without a network).
        hidden: The network's hidden units.
        output_gain: ``Gamma`` (None: the identity).
        joint_names: Names for the messages, one per joint.
    """

    M0: np.ndarray
    kd: np.ndarray
    lam: float
    period: float | None
    dt: float
    normal_row: np.ndarray
    stiffness: float
    fw: float | None = None
    hidden: int = HIDDEN_UNITS
    output_gain: np.ndarray | None = None
    joint_names: tuple[str, ...] = ()


def _joint(loop: Loop, vector: np.ndarray) -> str:
    j = int(np.argmax(np.abs(vector)))
    return repr(loop.joint_names[j]) if j < len(loop.joint_names) else str(j + 1)


def _rate(rate: float) -> str:
    return f"{rate:.3g} 1/s"


def check_stability(loop: Loop) -> None:
    """Refuse gains and steps with which the closed loop cannot be stable.

    The rates estimated, each against the control period ``T`` (sampled: ``rate T < 1``)
    or the integration step (continuous, RK4: ``rate dt < 2.5``):

    - the decay of ``r`` (Eq. 50): the eigenvalues of ``M(q0)^-1 Kd``;
    - the force and position errors: ``lambda``;
    - the contact mode: between two samples the plant's spring ``K`` acts on the arm
      uncancelled, like a delay of half a period; it stays damped by the ``r`` loop while
      ``K T / 2 < rho_n m_n`` (``m_n`` the inertia along the normal, ``rho_n`` the decay
      rate of ``r`` there), and the plant's RK4 step must resolve ``sqrt(K / m_n)``;
    - the network's output layer (Eq. 38): sampled, the loop of ``r`` and the weights is
      stable while ``Kd - T Fw (N + 1) Gamma`` stays positive definite (Jury's test on
      ``r[k+1] = r - T M^-1 (Kd r + h~)``, ``h~[k+1] = h~ + T Fw |sigma|^2 Gamma r``, with
      ``|sigma|^2 <= N + 1``).

    Raises:
        ConfigurationError: naming the key (``param``), the joint, the rate and a value
            that works.
    """
    rates = _check_decay(loop)
    _check_contact(loop)
    if loop.fw is not None:
        _check_learning(loop, float(rates[0]))


def _check_decay(loop: Loop) -> np.ndarray:
    """The decay rates of ``r`` (``M(q0)^-1 Kd``) and ``lambda`` against the step."""
    T = loop.period
    step, limit = (T, SAMPLED_LIMIT) if T is not None else (loop.dt, RK4_LIMIT)
    where = f"a {T:g} s control period" if T is not None else f"a {loop.dt:g} s RK4 step"
    rule = f"rate x {'period' if T is not None else 'dt'} < {limit:g}"
    ok_rate = limit / step
    # r: M r' = -Kd r.
    rates, modes = scipy.linalg.eigh(loop.kd, loop.M0)
    fastest = float(rates[-1])
    if fastest * step >= limit:
        works = KD_RATE / step if T is not None else default_rate(step)
        raise ConfigurationError(
            f"r decays at {_rate(fastest)} on joint {_joint(loop, modes[:, -1])}, too fast "
            f"for {where} ({rule}); kd_inertia = {works:.3g} (Kd = {works:.3g} M(q0), the "
            f"default) or kd <= {0.5 * ok_rate * float(np.linalg.eigvalsh(loop.M0)[0]):.3g} "
            "works",
            param="kd",
        )
    if loop.lam * step >= limit:
        raise ConfigurationError(
            f"the errors decay at lambda = {_rate(loop.lam)}, too fast for {where} ({rule}); "
            f"lambda <= {0.5 * ok_rate:.3g} works",
            param="lambda",
        )
    return rates


def _check_contact(loop: Loop) -> None:
    """The contact mode: damped by ``r`` between samples, resolved by the RK4 step."""
    T = loop.period
    where = f"a {T:g} s control period" if T is not None else f"a {loop.dt:g} s RK4 step"
    # Along the normal: the inertia m_n = 1 / (n^T J M^-1 J^T n) and the decay of r there,
    # rho_n = m_n a^T Kd a with a = M^-1 J^T n (the least-energy motion into the surface).
    a = np.linalg.solve(loop.M0, loop.normal_row)
    mass = 1.0 / float(loop.normal_row @ a)
    rho_n = mass * float(a @ loop.kd @ a)
    omega = math.sqrt(loop.stiffness / mass)
    if T is not None and loop.stiffness * T / 2 >= rho_n * mass:
        raise ConfigurationError(
            f"the contact mode (stiffness {loop.stiffness:g} N/m on {mass:.3g} kg, "
            f"{_rate(omega)}) is not damped by r (rate {_rate(rho_n)} along the normal) within "
            f"{where} (K T / 2 < rate x mass); a stiffness below {2 * rho_n * mass / T:.3g} "
            f"N/m, a control period below {2 * rho_n * mass / loop.stiffness:.3g} s or a "
            "larger kd works",
            param="stiffness",
        )
    if omega * loop.dt >= RK4_LIMIT:
        raise ConfigurationError(
            f"the contact mode (stiffness {loop.stiffness:g} N/m on {mass:.3g} kg) "
            f"oscillates at {_rate(omega)}, too fast for a {loop.dt:g} s RK4 step "
            f"(rate x dt < {RK4_LIMIT:g}); dt <= {0.5 * RK4_LIMIT / omega:.3g} s works",
            param="dt",
        )


def _check_learning(loop: Loop, slowest: float) -> None:
    """The network's output layer: damped by the slowest ``r`` decay; Jury's test sampled."""
    T = loop.period
    fw = float(loop.fw or 0.0)
    where = f"a {T:g} s control period" if T is not None else f"a {loop.dt:g} s RK4 step"
    rule = f"rate x dt < {RK4_LIMIT:g}"
    gamma = np.eye(loop.M0.shape[0]) if loop.output_gain is None else loop.output_gain
    gain = fw * (loop.hidden + 1)
    # r'' + (M^-1 Kd) r' + Fw |sigma|^2 M^-1 Gamma r = 0: the slowest damping against the
    # fastest learning frequency.
    learn, learn_mode = scipy.linalg.eigh(gamma, loop.M0)
    omega_l = math.sqrt(gain * float(learn[-1]))
    zeta = slowest / (2.0 * omega_l)
    if zeta < MIN_LEARNING_DAMPING:
        works = (slowest / (2.0 * MIN_LEARNING_DAMPING)) ** 2 / ((loop.hidden + 1) * learn[-1])
        raise ConfigurationError(
            f"the output layer's learning loop on joint {_joint(loop, learn_mode[:, -1])} "
            f"({_rate(omega_l)}) is damped at zeta = {zeta:.2g} by the slowest decay of r "
            f"({_rate(slowest)}), below {MIN_LEARNING_DAMPING:g}; Fw <= {works:.3g} works "
            "(or omit fw: it is derived from Kd)",
            param="Fw",
        )
    if T is not None:
        margin, mode = scipy.linalg.eigh(loop.kd, gamma)
        if margin[0] <= T * gain:
            works = 0.5 * float(margin[0]) / (T * (loop.hidden + 1))
            raise ConfigurationError(
                f"the output layer's learning loop is unstable at {where} on joint "
                f"{_joint(loop, mode[:, 0])} (Kd - T Fw (N+1) Gamma is not positive definite); "
                f'Fw <= {works:.3g} works, or output_scale = "inertia"',
                param="Fw",
            )
    elif omega_l * loop.dt >= RK4_LIMIT:
        works = fw * (0.5 * RK4_LIMIT / (omega_l * loop.dt)) ** 2
        raise ConfigurationError(
            f"the output layer's learning loop runs at {_rate(omega_l)}, too fast for "
            f"{where} ({rule}); Fw <= {works:.3g} works",
            param="Fw",
        )
