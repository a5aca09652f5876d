"""The hybrid force/position controller of Sec. 4 (Eq. 24-28, 38).

``tau = tau_e + h_hat(y) - Kd r`` (Eq. 28) with the filtered error
``r = q' - qr'`` (Eq. 49) and ``tau_e = J^T Fbar`` (Eq. 2). ``h_hat`` estimates the
robot function ``h = M qr'' + C qr' + G`` (Eq. 27) by one of four compensators:

``"known"`` (the controller's model), ``"nominal"`` (a model with wrong parameters, the
paper's "incorrect dynamics", the kinematics still true), ``"nn"`` (the network of
Eq. 23 alone, tuned by Eq. 38) or ``"nominal-nn"`` (both). The controller knows nothing
of the plant: [`HybridController.update`][hybridnn.control.interface.Controller.update] takes the
time, the measured ``q``, ``q'`` and contact force, and returns the torques.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnn._checks import gain_matrix, positive, vector
from hybridnn.control.compensators import (
    COMPENSATORS,
    USES_NETWORK,
    USES_NOMINAL,
    Compensator,
    nominal_model,
)
from hybridnn.control.compiled import (
    compiled_controller,
    current_core,
    fill_inputs,
    hybrid_output,
)
from hybridnn.control.decomposition import Damping, force_projectors
from hybridnn.control.feasibility import check_path_on_surface
from hybridnn.control.hybrid_output import HybridOutput, step_output
from hybridnn.control.interface import Controller, ControlOutput, Measurement
from hybridnn.control.kernels import ReferenceGains, hybrid_command, hybrid_reference
from hybridnn.control.moving_normal import MovingNormal
from hybridnn.control.network import NO_NETWORK, Network
from hybridnn.control.network_state import NetworkState
from hybridnn.control.normal_estimate import EstimatedNormal
from hybridnn.control.references import Profile, Reference, profile_maxima
from hybridnn.control.settings import ControllerSettings
from hybridnn.control.shaping import (
    BRAKING,
    TOUCH_SPEED,
    CommandLimits,
    ForceFilter,
    ForceIntegral,
    TouchCap,
    held_torques,
    integrate_force_error,
    network_start,
    soft_ramp,
    soft_start_time,
    urdf_word,
)
from hybridnn.control.surface_path import desired_orientation
from hybridnn.control.tuning import arm_defaults, checked_network
from hybridnn.core.controller import CoreController
from hybridnn.model.curved import CurvedSurface
from hybridnn.model.friction import Friction, joint_friction
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import Surface
from hybridnn.model.terms import DynamicsModel

__all__ = ["COMPENSATORS", "USES_NETWORK", "USES_NOMINAL", "Compensator", "HybridController"]

#: How far ahead the constructor checks that the desired path stays on the surface [s].
PATH_HORIZON = 10.0
_NO_STATE = np.zeros(0)
_NO_MATRIX = np.zeros((0, 0))


class HybridController(NetworkState, Controller):
    """Neural-network hybrid force/position controller (Kumar et al. 2011, Eq. 28).

    Its adaptive state is the network's weights
    ([`get_state`][hybridnn.control.hybrid.HybridController.get_state]: ``W`` then ``V``).
    """

    def __init__(
        self,
        robot: RobotModel,
        surface: Surface,
        force_ref: Profile,
        motion_ref: Profile,
        *,
        compensator: Compensator = "nominal-nn",
        nominal: DynamicsModel | None = None,
        network: Network | None = None,
        lam: float | None = None,
        kd: npt.ArrayLike | None = None,
        period: float = 1e-3,
        orientation: npt.ArrayLike | Callable[[float], Any] | None = None,
        posture_gain: float = 0.0,
        rest_posture: npt.ArrayLike | None = None,
        damping: Damping | None = None,
        torque_limit: npt.ArrayLike | str | None = "urdf",
        force_filter: float | None = None,
        torque_rate_limit: npt.ArrayLike | str | None = "urdf",
        soft_start: float | None = None,
        wrench_feedforward: bool = True,
        joint_friction: Friction | None = None,
        held_torque: npt.ArrayLike | str | None = "gravity",
        touch_speed: float | None = TOUCH_SPEED,
        force_integral: float | str | None = "derived",
        braking: float = BRAKING,
        check_path: bool = True,
    ) -> None:
        """Set up the controller.

        Args:
            robot: The controller's model of the arm: kinematics (``x``, ``J``, ``J'``)
                always, dynamics too with ``compensator="known"``.
            surface: The surface as the controller knows it (Assumption 2: known K).
            force_ref: Desired force profile ``t -> (Fd, Fd', Fd'')`` [N].
            motion_ref: Desired translational task trajectory ``t -> (xd, xd', xd'')`` [m].
            compensator: ``"known"``, ``"nominal"``, ``"nn"`` or ``"nominal-nn"``.
            nominal: Nominal dynamics for ``"nominal"`` and ``"nominal-nn"`` (for
                ``"nominal-nn"``, the default compensator, ``robot`` itself if omitted:
                the URDF's dynamics plus the network).
            network: The network for ``"nn"`` and ``"nominal-nn"``; if omitted, one with
                the defaults derived from the arm and the period
                ([`hybridnn.control.tuning.derive_defaults`][hybridnn.control.tuning.derive_defaults]:
                output gain ``M(q0)``, the nominal model's for ``"nominal-nn"``, ``Fw = k^2 / 6``,
                ``Gv = 1``, force inputs scaled by ``1 / max Fd``).
            lam: ``lambda`` of Eq. (25) [1/s], > 0; default ``k = 0.1 / period``.
            kd: ``Kd`` of Eq. (28): scalar, diagonal or SPD matrix [N m s/rad]; default
                ``k M(q0)``, ``q0`` being ``rest_posture``.
            period: Control period [s]; [`update`][hybridnn.control.interface.Controller.update]
                advances the weights by it.
            orientation: Desired tool rotation ``(3, 3)`` for a pose task, or one that
                moves: ``t -> (Rd, omega_d, alpha_d)`` (a
                [`NormalOrientation`][hybridnn.control.surface_path.NormalOrientation]).
            posture_gain: ``k`` of the null-space posture velocity
                ``qd' = -k (q - q_rest)`` [1/s] (redundant arms).
            rest_posture: ``q_rest``; the robot's reference configuration if omitted.
            damping: Damping of ``J+`` near singularities.
            torque_limit: Saturation of the command [N m], a scalar or one per joint;
                while a torque saturates, the network does not learn (anti-windup).
                ``"urdf"`` (the default, as in a scenario): the URDF's effort limits on
                the joints that have one; None: no saturation.
            force_filter: Cutoff of a first-order low-pass filter on the measured force
                [Hz], applied by [`update`][hybridnn.control.interface.Controller.update] (None: no
                filter). The force rate needs no filter: it is ``K J q'`` (Assumption 2), not a
                derivative of the sensor.
            torque_rate_limit: Largest change of the command per second [N m/s], a scalar
                or one per joint (None: none); ``"urdf"`` (the default, as in a scenario):
                the effort range in 50 periods where the URDF has efforts, applied by
                [`step`][hybridnn.control.hybrid.HybridController.step] only (a continuous-time run
                has no period). The first command after
                [`reset`][hybridnn.control.interface.Controller.reset] is not limited; limited steps
                count as saturated.
            soft_start: Ramp time of the reference [s] (0: none, the paper; default
                ``20 / k``, 0.2 s at 1 kHz): over ``[t0, t0 + soft_start]`` (``t0``: the
                first step's time) ``qr'`` is ``s(t) qr'`` with a quintic ``s`` from 0 to 1,
                so an arm at rest starts from the torque that holds it.
            wrench_feedforward: With a measured wrench (a 6-axis sensor), ``tau_e`` is
                ``J^T`` of the whole measured contact force, friction drag included, so it
                does not reach the position loop; False keeps the paper's ``J^T (n F)``.
            joint_friction: The model's joint friction (viscous and Coulomb), added to
                ``h_hat`` at ``qr'`` (None: the model has none).
            held_torque: The torque that holds the arm when the controller takes over
                [N m] (a real arm's measured joint torque, one per joint), or
                ``"gravity"``: the controller's model's gravity at ``rest_posture`` (the
                start). A network starts with this output less the model's share
                ([`Network.start_at`][]), so the arm is held from the first step
                instead of falling while the network learns gravity, and the torque-rate
                limit takes the first command from it. None: the network starts at zero
                and the first command is not rate-limited (the paper's Sec. 5).
            touch_speed: The largest speed into the surface at the first touch [m/s]:
                ``v_f`` is capped at ``k sqrt(touch_speed^2 + 2 braking gap)``, so the
                approach brakes and ``qr''`` does not step at contact (a torque step no
                rate limit follows). None: the paper's law.
            braking: The deceleration of that approach [m/s^2].
            force_integral: ``k_i`` [1/s] of an integral action on the force loop
                ([`ForceIntegral`][]: ``k_i I`` follows ``K J r / lambda``, what the arm did
                not follow of it, and is taken off ``v_f``), so a wrong model or a drag
                leaves no steady force error, in contact or not; ``"derived"``:
                ``lambda / 4``; None: none (the paper's law).
            check_path: Refuse a path that moves off the surface (False: not checked).

        Raises:
            ConfigurationError: for an unknown compensator, a missing nominal model,
                non-positive gains, a task with fewer rows than force directions.
            InfeasibleTaskError: for a desired path that moves off the surface (along a
                normal) within [`PATH_HORIZON`][].
        """
        nominal = nominal_model(compensator, nominal, robot)
        if check_path:
            check_path_on_surface(motion_ref, surface, PATH_HORIZON, robot.task)
        super().__init__(robot.nq, robot.nv, surface.p, period)
        self.robot = robot
        self.surface = surface
        self.force_ref = force_ref
        self.motion_ref = motion_ref
        self.compensator: Compensator = compensator
        self.name = compensator
        self.nominal = nominal
        posture_gain = positive(posture_gain, "posture_gain", allow_zero=True)
        rest = (
            robot.reference_configuration.copy()
            if rest_posture is None
            else vector(rest_posture, robot.nq, "rest_posture")
        )
        maxima = profile_maxima(force_ref)
        self.defaults = arm_defaults(
            robot,
            rest,
            period,
            p=surface.p,
            force_max=float(maxima.max()),
            nominal=nominal if compensator == "nominal-nn" else None,
            kd=None if kd is None else gain_matrix(kd, robot.nv, "kd"),
        )
        lam = self.defaults.lam if lam is None else positive(lam, "lambda")
        damping = damping or Damping()
        p = surface.p
        self.K = surface.K(robot.task)
        self.K_plus, self.K_minus = force_projectors(self.K)
        self.force_directions = surface.task_normals(robot.task)  # (p, m)
        rotation, self.orientation_ref = desired_orientation(orientation, robot.task)
        self.uses_network = compensator in USES_NETWORK
        held = held_torques(held_torque, robot, rest)
        self.network: Network | None = None
        if self.uses_network:
            model = nominal if compensator == "nominal-nn" else None  # its share: its gravity
            start = network_start(held, robot, rest, model)
            n_in = 2 * robot.nv + robot.nq + p
            net = network or self.defaults.network(n_in, robot.nv)
            self.network = checked_network(net, n_in, robot.nv, start)
        self._zero_h = np.zeros(robot.nv)  # h of no model (the kernel copies it)
        explicit_rate = torque_rate_limit is not None and not isinstance(torque_rate_limit, str)
        lim = self.limits = CommandLimits(
            robot.nv,
            self.period,
            urdf_word(torque_limit, "torque_limit", robot.effort_bounds()),
            urdf_word(torque_rate_limit, "torque_rate_limit", self.defaults.torque_rate_limit),
        )
        lim.start_from(held)  # the first command steps from the torque that held
        self.force_filter = None if force_filter is None else ForceFilter(force_filter, self.period)
        # The filter and the rate limit run once per period: no continuous-time version.
        estimated = isinstance(surface, EstimatedNormal)  # its estimate moves once a period
        self.sampled_only = force_filter is not None or explicit_rate or estimated
        self.joint_friction = joint_friction
        self.soft_start = soft_start_time(soft_start, self.defaults.soft_start)
        self._t0: float | None = None
        self._rated = False
        self.touch = TouchCap(surface, self.force_directions, lam, touch_speed, braking)
        curved = isinstance(surface, CurvedSurface)  # K, K+, K- and their rates at the tool
        self.moving = MovingNormal(surface, robot.task, self.touch) if curved else None
        self.integral = ForceIntegral(force_integral, lam, self.period, maxima)
        #: The resolved settings both paths are made from ([`configure`][] makes new ones).
        self.settings = self._resolved(
            lam, rest, posture_gain, damping, rotation, joint_friction, wrench_feedforward
        )
        #: The compiled core's evaluation of this controller (None: the Python path;
        #: [`hybridnn.control.compiled`][]). Set it to None for the Python path.
        self.core: CoreController | None = None
        self._apply(self.settings)
        self.core = compiled_controller(self)

    # --------------------------------------------------------------- settings
    def _resolved(
        self,
        lam: float,
        rest: np.ndarray,
        posture_gain: float,
        damping: Damping,
        rotation: np.ndarray | None,
        friction: Friction | None,
        wrench_feedforward: bool,
    ) -> ControllerSettings:
        """The settings of the parts made so far (the surface's, the touch cap's, the limits')."""
        none, t, integral, lim = _NO_STATE, self.touch, self.integral, self.limits
        friction = friction or Friction()
        on = integral.ki is not None
        return ControllerSettings(
            K=self.K,
            K_plus=self.K_plus,
            K_minus=self.K_minus,
            normals=self.force_directions,
            lam=lam,
            Kd=self.defaults.kd,
            period=self.period,
            rest=rest,
            threshold=damping.threshold,
            max_damping=damping.max_damping,
            offsets=t.offsets,
            touch_speed=t.speed or 0.0,
            braking=t.braking,
            release=t.release,
            ki=integral.ki or 0.0,
            band=integral.band if on else none,
            bound=integral.bound if on else none,
            torque_limit=none if lim.torque_limit is None else lim.torque_limit,
            torque_rate_limit=none if lim.torque_rate_limit is None else lim.torque_rate_limit,
            orientation=_NO_MATRIX if rotation is None else rotation,
            posture_gain=posture_gain,
            joint_damping=np.asarray(friction.joint_damping or (), dtype=float),
            joint_coulomb=np.asarray(friction.joint_coulomb or (), dtype=float),
            joint_slip=friction.joint_slip_speed,
            wrench_feedforward=wrench_feedforward,
        )

    def configure(self, **changes: Any) -> None:
        """Change settings by name ([`ControllerSettings`][]' fields): both paths made again.

        The new settings are checked as a whole; the Python path's gains, limits, touch cap
        and force integral and the compiled core are made from them (the core on its next
        call). Derived values are not derived again: ``configure(lam=...)`` changes
        ``lambda`` alone, not the gains once derived from it.

        Raises:
            ConfigurationError: for a name that is no setting (they are listed), or a value
                the settings refuse.
        """
        self._apply(self.settings.replace(**changes))

    def _apply(self, s: ControllerSettings) -> None:
        """The Python path's parts made from the settings ``s`` (writable copies)."""
        self.settings = s
        self.period = s.period
        copy = np.array
        self.K, self.K_plus, self.K_minus = copy(s.K), copy(s.K_plus), copy(s.K_minus)
        self.force_directions = copy(s.normals)
        t = self.touch
        t.offsets, t.speed, t.braking = copy(s.offsets), s.touch_speed or None, s.braking
        t.release, t.normals = copy(s.release), self.force_directions
        i, size = self.integral, s.p if s.ki > 0.0 else 0
        i.ki, i.period = s.ki or None, s.period
        if i.value.size != size:
            i.value, i.engaged = np.zeros(size), np.zeros(size, dtype=bool)
        old = self.limits
        self.limits = CommandLimits(
            s.nv,
            s.period,
            copy(s.torque_limit) if s.torque_limit.size else None,
            copy(s.torque_rate_limit) if s.torque_rate_limit.size else None,
        )
        self.limits.held, self.limits.last = old.held, old.last
        self._Kd, self._rest = copy(s.Kd), copy(s.rest)
        self._joint = (copy(s.joint_damping), copy(s.joint_coulomb), s.joint_slip)
        self.gains = self.reference_gains()

    @property
    def lam(self) -> float:
        """``lambda`` of Eq. (25) [1/s] (set it: [`configure`][])."""
        return self.settings.lam

    @lam.setter
    def lam(self, value: float) -> None:
        self.configure(lam=value)

    @property
    def Kd(self) -> np.ndarray:  # noqa: N802 - the paper's name
        """``Kd`` of Eq. (28) ``(nv, nv)`` (set it: [`configure`][])."""
        return self._Kd

    @Kd.setter
    def Kd(self, value: npt.ArrayLike) -> None:  # noqa: N802
        self.configure(Kd=gain_matrix(value, self.nv, "kd"))

    @property
    def posture_gain(self) -> float:
        """``k`` of the null-space posture velocity [1/s] (set it: [`configure`][])."""
        return self.settings.posture_gain

    @posture_gain.setter
    def posture_gain(self, value: float) -> None:
        self.configure(posture_gain=value)

    @property
    def rest_posture(self) -> np.ndarray:
        """``q_rest`` (set it: [`configure`][] with ``rest``)."""
        return self._rest

    @rest_posture.setter
    def rest_posture(self, value: npt.ArrayLike) -> None:
        self.configure(rest=vector(value, self.nq, "rest_posture"))

    @property
    def damping(self) -> Damping:
        """The damping of ``J+`` near singularities (the settings' threshold, largest ``mu``)."""
        return Damping(self.settings.threshold, self.settings.max_damping)

    @property
    def orientation(self) -> np.ndarray | None:
        """A pose task's desired rotation at the start (None: a position task)."""
        o = self.settings.orientation
        return o if o.size else None

    @property
    def torque_limit(self) -> np.ndarray | None:
        """The torque limit per joint [N m] (None: none)."""
        return self.limits.torque_limit

    @property
    def torque_rate_limit(self) -> np.ndarray | None:
        """The torque-rate limit per joint [N m/s] (None: none)."""
        return self.limits.torque_rate_limit

    @property
    def touch_speed(self) -> float | None:
        """The touch cap's speed [m/s] (None: no cap)."""
        return self.touch.speed

    @property
    def wrench_feedforward(self) -> bool:
        """Whether a measured wrench gives ``tau_e`` (``J^T w``)."""
        return self.settings.wrench_feedforward

    def reference_gains(self) -> ReferenceGains:
        """The settings the reference kernel takes (made again where ``K`` changes)."""
        s = self.settings
        return ReferenceGains(
            self.K,
            self.K_plus,
            self.K_minus,
            s.lam,
            s.threshold,
            s.max_damping,
            self.touch.offsets,
            s.touch_speed,
            s.braking,
            s.ki,
            s.K_plus_rate if s.K_plus_rate.size else _NO_MATRIX,
            s.K_minus_rate if s.K_minus_rate.size else _NO_MATRIX,
        )

    # ------------------------------------------------------------------ steps
    def reset_state(self) -> None:
        """Back to the initial network weights, an empty force filter, a new start."""
        if self.network is not None:
            self.network.reset()
        if self.force_filter is not None:
            self.force_filter.reset()
        self.limits.reset()
        self._t0 = None
        self.touch.reset()
        self.integral.reset()
        if isinstance(self.surface, EstimatedNormal):
            self.surface.reset()

    def step(self, measurement: Measurement) -> ControlOutput:
        """One sampled step: bad samples held, the force filter, evaluate and advance."""
        self._t0 = measurement.t if self._t0 is None else self._t0
        measurement = self.guard(measurement)  # before the filter: a NaN would stay in it
        if isinstance(self.surface, EstimatedNormal):  # its normal from the wrench
            J = self.robot.task_kinematics(measurement.q, measurement.v)[0]
            measurement = self.surface.observe(measurement, (J @ measurement.v)[:3], self.period)
        if self.force_filter is not None:
            measurement = measurement._replace(force=self.force_filter(measurement.force))
        self._rated = True  # the torque-rate limit acts between sampled steps only
        try:
            out = self.evaluate(measurement)
        finally:
            self._rated = False
        if out.state_rate.size:
            self.advance(out.state_rate, self.period)
        self.limits.record(out.tau)
        F, s, value = measurement.force, self.settings, self.integral.value
        if value.size:  # ForceIntegral.record, with the settings' rates and bound
            J = self.robot.kinematics(measurement.q)[2]
            tracking = self.gains.K @ (J @ out.r)  # K J r: the force rate not followed
            integrate_force_error(value, tracking, s.bound, s.period, s.ki, s.lam, out.saturated)
        self.touch.record(F, out.force_desired, out.x)
        out.fault = self.guard.fault
        return out

    def _model_h(self, q: np.ndarray, v: np.ndarray, w: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``M a + C w + G`` of the model or nominal model (RNEA for a robot), 0 for none."""
        model = {"known": self.robot, "nn": None}.get(self.compensator, self.nominal)
        if model is None:
            return self._zero_h
        if isinstance(model, RobotModel):
            return model.h(q, v, w, a, check=False)
        t = model.terms(q, v)
        return t.M @ a + t.C @ w + t.G

    def _follow(
        self, moving: MovingNormal, x: np.ndarray, xdot: np.ndarray, xd: Reference
    ) -> Reference:
        """The gains and the force directions at ``x``; the told plane's path on the estimate."""
        self.gains, self.force_directions = moving(self.gains, x, xdot, self.robot.m)
        if isinstance(self.surface, EstimatedNormal):
            return self.surface.lift(xd, x)
        return xd

    def _rotations(
        self, t: float, rotation: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(R, Rd, omega_d, alpha_d)`` for the kernel (empty arrays: none, or still)."""
        if self.orientation is None:
            return _NO_MATRIX, _NO_MATRIX, _NO_STATE, _NO_STATE
        if self.orientation_ref is None:
            return rotation, self.orientation, _NO_STATE, _NO_STATE
        Rd, w_d, a_d = self.orientation_ref(t)
        return rotation, Rd, w_d, a_d

    def started(self, t: float) -> None:
        """Take ``t`` as the first step's time (steps made elsewhere: a compiled loop)."""
        self._t0 = t

    def references(self, t: float) -> tuple[Reference, Reference, tuple[float, float]]:
        """``(Fd, xd, (s, s'))`` at ``t``: the force and motion references, the soft start's."""
        ramp = soft_ramp(t - (self._t0 or 0.0), self.soft_start) if self.soft_start else (1.0, 0.0)
        return self.force_ref(t), self.motion_ref(t), ramp

    def _compiled(
        self,
        core: CoreController,
        m: Measurement,
        refs: tuple[Reference, Reference, tuple[float, float]],
        posture: tuple[np.ndarray, np.ndarray],
    ) -> HybridOutput:
        """The evaluation by the compiled core (brought up to the controller's settings)."""
        core = current_core(self, core)
        _, Rd, w_d, a_d = self._rotations(m.t, _NO_MATRIX)
        last = self.limits.last if self._rated and self.limits.last.size else _NO_STATE
        inputs = fill_inputs(core, self, m, refs, (Rd, w_d, a_d), posture, last)
        return hybrid_output(core.evaluate(inputs), refs[0].value, refs[1].value)

    def evaluate(self, measurement: Measurement) -> HybridOutput:
        """The torques of Eq. (28) and the weight rates of Eq. (38); nothing changes."""
        t, q, v, F = measurement.t, measurement.q, measurement.v, measurement.force
        refs = self.references(t)
        fd, xd, (s, s_dot) = refs
        settings = self.settings
        qd_dot = qd_ddot = _NO_STATE  # no null-space objective: the J- terms vanish
        if settings.posture_gain > 0.0:
            g = settings.posture_gain
            qd_dot, qd_ddot = -g * self.robot.difference(self._rest, q), -g * v
        if self.core is not None:  # the same arithmetic in one compiled call
            return self._compiled(self.core, measurement, refs, (qd_dot, qd_ddot))
        w = measurement.wrench
        wrench = w if w is not None and settings.wrench_feedforward else _NO_STATE
        robot = self.robot
        J, Jdot, position, rotation = robot.task_kinematics(q, v)
        x = position[:2] if robot.task == "planar" else position
        if self.moving is not None:  # a curved surface: K and its rates, the path, at x
            xd = self._follow(self.moving, x, (J @ v)[: x.size], xd)
        R, Rd, w_d, a_d = self._rotations(t, rotation)
        nv = robot.nv
        # Eq. (24)-(26), (48)-(49) and their rates; F' = K J q' in contact (Assumption 2).
        net = self.network
        # The step's buffer: qr', qr'', r, tau, h_hat, then the weight rates.
        buf = np.empty(5 * nv + (0 if net is None else net.size))
        # The named groups go unpacked (mypy does not unpack a named tuple's fields).
        condition, mu, nullspace = hybrid_reference(
            J,
            Jdot,
            v,
            x,
            F,
            *fd,
            *xd,
            R,
            Rd,
            w_d,
            a_d,
            *self.gains,  # type: ignore[arg-type]
            qd_dot,
            qd_ddot,
            s,
            s_dot,
            self.touch.armed,
            self.integral.value,
            buf,
        )
        qr_dot, qr_ddot = buf[:nv], buf[nv : 2 * nv]
        # h_hat = M qr'' + C qr' + G (Eq. 27) of the model, plus the network's (Eq. 23).
        h_model = self._model_h(q, v, qr_dot, qr_ddot)
        damping, coulomb, slip = self._joint
        if damping.size or coulomb.size:  # the model's joint friction, at qr'
            h_model = h_model + joint_friction(qr_dot, damping, coulomb, slip)
        # Eq. (2), (28), (38): tau = J^T Fbar + h_hat - Kd r within the limits, W' and V'.
        bounds = self.limits.bounds if self._rated else self.limits.unrated
        saturated = hybrid_command(
            J,
            h_model,
            self._Kd,
            F,
            self.force_directions,
            wrench,
            q,
            v,
            *bounds,
            *(NO_NETWORK if net is None else net.kernel_settings),  # type: ignore[arg-type]
            buf,
        )
        return step_output(buf, nv, fd.value, xd.value, x, condition, mu, nullspace, saturated)
