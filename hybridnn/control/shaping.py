"""What a digital torque interface does around a control law: limits, a filter, a soft start.

- [`CommandLimits`][]: the command saturated at the torque limits and kept within a
  rate limit of the previous period's (libfranka, for one, refuses more than 1000 N m/s);
- [`ForceFilter`][]: a first-order low-pass on the measured force, once per period;
- [`soft_ramp`][]: the quintic ``s(u) = 10 u^3 - 15 u^4 + 6 u^5`` that a soft start
  multiplies the reference velocity by (zero value, rate and acceleration at ``u = 0``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from hybridnn._checks import positive, vector
from hybridnn._jit import kernel
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.robot import RobotModel
from hybridnn.model.terms import DynamicsModel

#: The default touch speed [m/s] and braking [m/s^2] of the approach ([`TouchCap`][]),
#: and the gap beyond which the tool is in free space, arming the touch's cap [m].
TOUCH_SPEED, BRAKING, FREE_GAP = 0.01, 1.0, 1e-4
#: The default rate of the force integral action, as a share of lambda: ``k_i I`` follows
#: what the arm did not follow of the force loop at ``k_i`` = lambda / 4.
FORCE_INTEGRAL_SHARE = 0.25
#: The band around Fd handed to the compiled core with the integral (its former engage
#: band; the Python rule needs none), as a share of Fd.
ENGAGE_BAND = 0.02


def _per_joint(value: npt.ArrayLike, nv: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    try:
        out = np.broadcast_to(arr, (nv,)).copy()
    except ValueError as exc:
        raise ConfigurationError(
            f"{name} must be a number or {nv} numbers, got {value!r}", param=name
        ) from exc
    if np.any(np.isnan(out)) or np.any(out <= 0):  # inf: no limit on that joint
        raise ConfigurationError(f"{name} must be > 0, got {value!r}", param=name)
    return out


@kernel
def limit_command(
    tau: np.ndarray, last: np.ndarray, max_change: np.ndarray, torque_limit: np.ndarray
) -> tuple[np.ndarray, bool]:
    """``tau`` within ``last +- max_change`` then ``+- torque_limit``, and whether it was cut.

    An empty ``last`` or ``max_change`` means no rate limit, an empty ``torque_limit`` none.
    """
    out = tau.copy()
    if last.size > 0 and max_change.size > 0:
        for i in range(out.size):
            out[i] = min(max(out[i], last[i] - max_change[i]), last[i] + max_change[i])
    if torque_limit.size > 0:
        for i in range(out.size):
            out[i] = min(max(out[i], -torque_limit[i]), torque_limit[i])
    cut = False
    for i in range(out.size):
        if out[i] != tau[i]:
            cut = True
    return out, cut


class CommandBounds(NamedTuple):
    """What bounds one command; an empty array stands for none.

    Attributes:
        last: The previous command (empty: none yet).
        max_change: The largest change per control period (empty: no rate limit).
        torque_limit: The torque limit (empty: none).
    """

    last: np.ndarray
    max_change: np.ndarray
    torque_limit: np.ndarray


class CommandLimits:
    """The torque limits and the torque-rate limit of a command, per joint.

    Attributes:
        torque_limit: ``|tau| <= torque_limit`` [N m] (None: none).
        torque_rate_limit: ``|tau - tau_prev| <= period * torque_rate_limit`` [N m/s]
            (None: none). The first command after
            [`reset`][hybridnn.control.shaping.CommandLimits.reset] is limited from the
            torque the arm held before ([`start_from`][]), as a real torque interface
            takes over from its brakes or its previous controller; unlimited if none is
            given.
    """

    def __init__(
        self,
        nv: int,
        period: float,
        torque_limit: npt.ArrayLike | None = None,
        torque_rate_limit: npt.ArrayLike | None = None,
    ) -> None:
        """Check the limits (a scalar or one per joint, > 0).

        Raises:
            ConfigurationError: for a limit that is not positive, or of the wrong size.
        """
        self.nv = nv
        self.torque_limit = (
            None if torque_limit is None else _per_joint(torque_limit, nv, "torque_limit")
        )
        self.torque_rate_limit = (
            None
            if torque_rate_limit is None
            else _per_joint(torque_rate_limit, nv, "torque_rate_limit")
        )
        self._max_change = (
            None if self.torque_rate_limit is None else self.torque_rate_limit * period
        )
        none = np.zeros(0)
        self._bounds = (
            none if self._max_change is None else self._max_change,
            none if self.torque_limit is None else self.torque_limit,
        )
        self.last = self._none = none
        self.held: np.ndarray | None = None

    def start_from(self, held: npt.ArrayLike | None) -> None:
        """Limit the first command after each reset from ``held`` [N m] (None: unlimited).

        Raises:
            ShapeError: for torques of the wrong size or with NaN.
        """
        self.held = None if held is None else vector(held, self.nv, "held_torque")
        self.reset()

    @property
    def bounds(self) -> CommandBounds:
        """The last command and the limits, for [`limit_command`][]."""
        return CommandBounds(self.last, *self._bounds)

    @property
    def unrated(self) -> CommandBounds:
        """The torque limit alone: a continuous-time command has no previous period."""
        return CommandBounds(self._none, self._none, self._bounds[1])

    def record(self, tau: np.ndarray) -> None:
        """The command sent this period (the rate limit's reference for the next)."""
        self.last = tau

    def reset(self) -> None:
        """Forget the previous command: the next is limited from the held torque, if any."""
        rated = self._max_change is not None and self.held is not None
        self.last = self.held.copy() if rated and self.held is not None else np.zeros(0)


class ForceFilter:
    """First-order low-pass sampled at the control period: ``y += alpha (u - y)``."""

    def __init__(self, cutoff: float, period: float) -> None:
        """A filter of ``cutoff`` [Hz] run every ``period`` [s].

        Raises:
            ConfigurationError: for a cutoff that is not positive.
        """
        self.cutoff = positive(cutoff, "force_filter")
        self._alpha = 1.0 - np.exp(-2.0 * np.pi * self.cutoff * period)
        self._y: np.ndarray | None = None

    def __call__(self, force: np.ndarray) -> np.ndarray:
        """The filtered force after this sample (the first sample passes through)."""
        self._y = force.copy() if self._y is None else self._y + self._alpha * (force - self._y)
        return self._y

    def reset(self) -> None:
        """Empty the filter."""
        self._y = None


@kernel
def touch_latch(
    armed: np.ndarray,
    offsets: np.ndarray,
    normals: np.ndarray,
    x: np.ndarray,
    force: np.ndarray,
    force_desired: np.ndarray,
    release: np.ndarray,
) -> None:
    """[`TouchCap`][]'s latch, in place: armed off a plane, released near ``Fd``."""
    for i in range(armed.size):
        if force[i] > 0.0:
            if force_desired[i] - force[i] <= release[i]:
                armed[i] = 0.0
        else:
            gap = offsets[i]
            for j in range(x.size):
                gap -= normals[i, j] * x[j]
            if gap > FREE_GAP:
                armed[i] = 1.0


@kernel
def integrate_force_error(
    value: np.ndarray,
    tracking: np.ndarray,
    bound: np.ndarray,
    period: float,
    ki: float,
    lam: float,
    limited: bool,
) -> None:
    """[`ForceIntegral`][]'s step, in place: ``I += T (K J r / lambda - k_i I)``, bounded.

    ``tracking`` is ``K J r`` per direction [N/s]; nothing moves while ``limited``.
    """
    if limited:
        return
    for i in range(value.size):
        rate = tracking[i] / lam - ki * value[i]
        value[i] = min(max(value[i] + period * rate, -bound[i]), bound[i])


class TouchCap:
    """The approach and the first touch at a bounded speed (the kernel applies the cap).

    Toward each plane ``v_f`` is capped at ``k sqrt(v_t^2 + 2 a g)`` in free space (``g``
    the gap to the plane as the controller knows it) and at ``k v_t`` in the loading after a
    touch from free space (armed while the tool is more than ``FREE_GAP`` off the plane,
    released once ``lambda (Fd - F) <= k v_t``, where the cap stops binding), so that the
    reference velocity is continuous through the touch and ``qr''`` does not step by
    ``lambda`` times the approach speed. The latch runs once per period
    ([`record`][hybridnn.control.shaping.TouchCap.record]): a continuous-time run brakes the
    approach but does not cap the loading.

    Args:
        surface: The surface as the controller knows it (``planes``, ``K``).
        normals: The task normals ``(p, m)``.
        lam: ``lambda`` [1/s].
        speed: The touch speed ``v_t`` [m/s], or None: no cap (the paper's law).
        braking: The approach's deceleration ``a`` [m/s^2].

    Raises:
        ConfigurationError: for a speed or braking that is not positive.
    """

    def __init__(
        self, surface: Any, normals: np.ndarray, lam: float, speed: float | None, braking: float
    ) -> None:
        self.speed = None if speed is None else positive(speed, "touch_speed")
        self.braking = positive(braking, "braking")
        offsets = np.array([pl.normal @ pl.point for pl in surface.planes])  # n . x_e
        self.offsets = np.zeros(0) if speed is None else offsets  # empty: no cap
        self.normals = normals
        self.armed = np.zeros(surface.p)
        stiffness = np.array([pl.stiffness for pl in surface.planes])
        self.release = (self.speed or 0.0) * stiffness / lam  # lambda (Fd - F) <= k v_t

    def record(self, force: np.ndarray, force_desired: np.ndarray, x: np.ndarray) -> None:
        """After a period: armed in free space, released near ``Fd``."""
        if self.offsets.size:
            touch_latch(
                self.armed, self.offsets, self.normals, x, force, force_desired, self.release
            )

    def reset(self) -> None:
        """A new start: nothing armed."""
        self.armed[:] = 0.0


class ForceIntegral:
    """The force integral ``I`` per force direction [N s], stepped once a control period.

    The reference kernel takes ``lambda k_i I`` off the force loop's ``v_f`` after the touch
    cap. ``I`` follows, at the rate ``k_i``, the part of ``v_f / lambda`` the arm did not
    follow, ``K J r / lambda`` (``r = q' - qr'``): ``I' = K J r / lambda - k_i I``.

    - An arm that follows its reference (``r = 0``) leaves ``I`` at zero: the loading after
      a start or a touch is the paper's law, at the touch cap's speed, with no windup.
    - A steady ``r`` from a wrong model, a drag or joint friction (``Kd r`` is the torque the
      model lacks) makes ``I`` settle at ``K J r / (lambda k_i)``, where the force loop's
      ``v_f`` asks again what the arm does: the force error goes to zero from above or below,
      and an approach that a model too heavy holds off the surface reaches it at the touch
      cap's speed. After a step of such a torque the force error rises and decays at
      ``k_i``, without crossing zero.

    It does not step while the command is limited, and ``k_i |I|`` stays within half the
    largest desired force. A continuous-time run has no period to step it: it stays zero.

    Args:
        ki: ``k_i`` [1/s]; ``"derived"``: ``FORCE_INTEGRAL_SHARE * lam``; None: no
            integral action (the paper).
        lam: ``lambda`` [1/s].
        period: Control period [s].
        force_max: Largest desired force per direction [N].

    Raises:
        ConfigurationError: for a ``ki`` that is not positive, or another word.
    """

    def __init__(
        self, ki: float | str | None, lam: float, period: float, force_max: np.ndarray
    ) -> None:
        if ki == "derived":
            ki = FORCE_INTEGRAL_SHARE * lam
        if isinstance(ki, str):
            raise ConfigurationError(
                f"force_integral: {ki!r} is not a rate", param="force_integral"
            )
        self.ki = None if ki is None else positive(ki, "force_integral")
        self.lam = lam
        self.period = period
        self.value = np.zeros(0 if ki is None else force_max.size)
        #: The compiled core's loop state beside ``I`` (its former engage latch).
        self.engaged = np.zeros(self.value.size, dtype=bool)
        self._bound = 0.5 * force_max / (self.ki or 1.0)
        self._band = ENGAGE_BAND * force_max

    @property
    def band(self) -> np.ndarray:
        """The band handed to the compiled core with the integral, per direction [N]."""
        return self._band

    @property
    def bound(self) -> np.ndarray:
        """The bound on ``|I|`` per direction [N s]."""
        return self._bound

    def record(self, tracking: np.ndarray, limited: bool) -> None:
        """After a period: ``I`` toward ``K J r / (lambda k_i)``, unless the command was limited.

        Args:
            tracking: ``K J r`` per direction [N/s], at this period's measurement.
            limited: Whether the command was cut by a limit.
        """
        if self.value.size:
            integrate_force_error(
                self.value, tracking, self._bound, self.period, self.ki or 0.0, self.lam, limited
            )

    def reset(self) -> None:
        """Back to zero."""
        self.value[:] = 0.0
        self.engaged[:] = False


def soft_ramp(t: float, duration: float) -> tuple[float, float]:
    """``s(t)`` and ``s'(t)`` of a quintic ramp from 0 at ``t <= 0`` to 1 at ``t >= duration``."""
    u = t / duration
    if u >= 1.0:
        return 1.0, 0.0
    if u <= 0.0:
        return 0.0, 0.0
    return u**3 * (10.0 - 15.0 * u + 6.0 * u * u), 30.0 * u * u * (1.0 - u) ** 2 / duration


def urdf_word(value: Any, name: str, urdf: np.ndarray | None) -> Any:
    """A limit as given, or for ``"urdf"`` the URDF's (None where it has none).

    Raises:
        ConfigurationError: for another word.
    """
    if not isinstance(value, str):
        return value
    if value != "urdf":
        raise ConfigurationError(
            f'{name} must be numbers, "urdf" or None, got {value!r}', param=name
        )
    return urdf


def held_torques(
    held: npt.ArrayLike | str | None, robot: RobotModel, q: np.ndarray
) -> np.ndarray | None:
    """The torque holding the arm at ``q`` [N m]: given, or ``"gravity"`` (the model's).

    None (``held`` None): none is known.

    Raises:
        ConfigurationError: for another word.
        ShapeError: for torques of the wrong size or with NaN.
    """
    if held is None:
        return None
    if isinstance(held, str) and held == "gravity":
        return robot.terms(q, np.zeros(robot.nv)).G
    if isinstance(held, str):
        raise ConfigurationError(f"held_torque: {held!r} is not torques", param="held_torque")
    return vector(held, robot.nv, "held_torque")


def soft_start_time(given: float | None, derived: float) -> float:
    """The soft start's ramp time [s]: as given (0: none), else the derived one.

    Raises:
        ConfigurationError: for a negative or non-finite time.
    """
    return derived if given is None else positive(given, "soft_start", allow_zero=True)


def network_start(
    held: np.ndarray | None,
    robot: RobotModel,
    q: np.ndarray,
    model: DynamicsModel | None,
) -> np.ndarray | None:
    """Where a network's output starts [N m]: the held torque less the model's gravity.

    None (``held`` None): at zero, the paper's start.
    """
    if held is None or model is None:
        return held
    return held - model.terms(q, np.zeros(robot.nv)).G
