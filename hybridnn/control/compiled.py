"""The hybrid controller's compiled evaluation: which controllers the core takes, and how.

[`HybridController`][hybridnn.control.hybrid.HybridController] evaluates by one call of the
compiled core ([`hybridnn.core.controller`][]) when it is built and the controller is one
it computes: a surface of planes as the controller knows it (not a curved one, whose
``K`` moves with the tool, nor an estimated normal), a model that is a
[`RobotModel`][hybridnn.model.robot.RobotModel] (or none). Otherwise, or with
``HYBRIDNN_CORE=0``, the Python path (the same arithmetic, tested equal to 1e-12) runs.

The core is made from the controller's
[`ControllerSettings`][hybridnn.control.settings.ControllerSettings], the same object its
Python path is made from: [`native_settings`][] hands over every field by name into the
core's typed struct. A setting changed afterwards is a new settings object
([`HybridController.configure`][hybridnn.control.hybrid.HybridController.configure]), and the
core is configured from it again ([`current_core`][]); the gains a subclass moves each step
(``K``, ``K+``, ``K-``, the force directions) and a network put in since are handed over too.
"""

from __future__ import annotations

from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from hybridnn.control.hybrid_output import HybridOutput
from hybridnn.control.normal_estimate import EstimatedNormal
from hybridnn.control.settings import ControllerSettings
from hybridnn.control.shaping import FREE_GAP
from hybridnn.core import load, say_missing
from hybridnn.core.controller import CoreController
from hybridnn.model.robot import RobotModel

if TYPE_CHECKING:
    from hybridnn.control.hybrid import HybridController
    from hybridnn.control.network import Network


def native_settings(lib: ModuleType, s: ControllerSettings) -> Any:
    """The core's ``ControllerSettings`` of ``s``: every field, by its name."""
    out = lib.ControllerSettings()
    out.K, out.K_plus, out.K_minus = s.K, s.K_plus, s.K_minus
    out.K_plus_rate, out.K_minus_rate = _matrix(s.K_plus_rate), _matrix(s.K_minus_rate)
    out.normals, out.lam = s.normals, s.lam
    out.threshold, out.max_damping = s.threshold, s.max_damping
    out.offsets, out.touch_speed, out.braking = s.offsets, s.touch_speed, s.braking
    out.release, out.ki, out.band, out.bound = s.release, s.ki, s.band, s.bound
    out.Kd, out.torque_limit, out.torque_rate_limit = s.Kd, s.torque_limit, s.torque_rate_limit
    out.period, out.orientation = s.period, _matrix(s.orientation)
    out.posture_gain, out.rest = s.posture_gain, s.rest
    out.joint_damping, out.joint_coulomb = s.joint_damping, s.joint_coulomb
    out.joint_slip, out.wrench_feedforward = s.joint_slip, s.wrench_feedforward
    return out


def _matrix(a: np.ndarray) -> np.ndarray:
    """A matrix field: an empty one as ``(0, 0)``."""
    return a if a.size else np.zeros((0, 0))


def network_settings(lib: ModuleType, network: Network) -> Any:
    """The core's ``NetworkSettings`` of ``network``'s kernel settings and norm bound."""
    k, out = network.kernel_settings, lib.NetworkSettings()
    out.scale_aug, out.gamma = k.scale_aug, _matrix(k.gamma)
    out.fw, out.Fw, out.gv, out.Gv = k.fw, _matrix(k.Fw), k.gv, _matrix(k.Gv)
    out.law, out.kappa, out.max_norm = int(k.law), k.kappa, network.max_norm or 0.0
    return out


def core_takes(lib: Any, ctrl: HybridController) -> bool:
    """Whether the core computes ``ctrl``'s surface and force integral.

    Not a curved surface (``K`` moves with the tool) or an estimated normal; and, with a
    force integral, only a core whose integral is the controller's (``I`` following
    ``K J r / lambda``, ``TRACKING_INTEGRAL``), not the former one engaged near ``Fd``.
    """
    if ctrl.moving is not None or isinstance(ctrl.surface, EstimatedNormal):
        return False
    return not ctrl.integral.ki or bool(getattr(lib, "TRACKING_INTEGRAL", False))


def compiled_controller(ctrl: HybridController) -> CoreController | None:
    """The core's evaluation of ``ctrl`` (made from its settings), or None: Python's."""
    lib = load()
    if lib is None:
        say_missing()  # once per process (not with HYBRIDNN_CORE=0)
        return None
    if not core_takes(lib, ctrl):
        return None
    model = {"known": ctrl.robot, "nn": None}.get(ctrl.compensator, ctrl.nominal)
    if model is not None and not isinstance(model, RobotModel):
        return None  # a closed-form model: Python's
    robot = ctrl.robot
    core = CoreController(
        lib,
        robot.model,
        None if model is None else model.model,
        robot.frame_id,
        robot.m,
        2 if robot.task == "planar" else 3,
        native_settings(lib, ctrl.settings),
        FREE_GAP,
    )
    core.source = ctrl.settings
    bind_network(core, ctrl.network)
    core.gains = ctrl.gains
    return core


def bind_network(core: CoreController, network: Network | None) -> None:
    """The core reads ``network``'s weights (None: no network)."""
    if network is None:
        core.bind(None, None, 0, 0, None)
        return
    k = network.kernel_settings  # W, V: views of one flat buffer
    theta = k.W.base if k.W.base is not None else k.W
    gains = network_settings(core.lib, network)
    core.bind(network, theta, network.n_inputs, network.hidden, gains)


def current_core(ctrl: HybridController, core: CoreController) -> CoreController:
    """``core`` brought up to ``ctrl``: its settings, its network, the gains it moved."""
    if core.source is not ctrl.settings:  # a new settings object: configured from it
        core.configure(native_settings(core.lib, ctrl.settings))
        core.source, core.gains = ctrl.settings, None
    if core.network is not ctrl.network:
        bind_network(core, ctrl.network)
    if core.gains is not ctrl.gains:  # a subclass moves K (a stiffness estimate)
        g = ctrl.gains
        core.native.move_gains(g.K, g.K_plus, g.K_minus, ctrl.force_directions)
        core.gains = g
    return core


def fill_inputs(
    core: CoreController,
    ctrl: HybridController,
    m: Any,
    references: tuple[Any, Any, tuple[float, float]],
    rotation: tuple[np.ndarray, np.ndarray, np.ndarray],
    posture: tuple[np.ndarray, np.ndarray],
    last: np.ndarray,
) -> Any:
    """The core's ``Inputs`` of one evaluation (the measurement ``m``, references, state)."""
    fd, xd, (s, s_dot) = references
    inp = core.inputs
    inp.s, inp.s_dot, inp.q, inp.v, inp.force = s, s_dot, m.q, m.v, m.force
    inp.fd, inp.fd_rate, inp.fd_accel = fd
    inp.xd, inp.xd_rate, inp.xd_accel = xd
    inp.qd_dot, inp.qd_ddot = posture
    inp.armed, inp.integral = ctrl.touch.armed, ctrl.integral.value
    Rd, omega_d, alpha_d = rotation
    _put(core, "Rd", Rd)  # a constant rotation is handed over once (a matrix costs most)
    _put(core, "omega_d", omega_d)
    _put(core, "alpha_d", alpha_d)
    _put(core, "wrench", _EMPTY if m.wrench is None else m.wrench)
    _put(core, "last", last)
    return inp


def _put(core: CoreController, name: str, value: np.ndarray) -> None:
    """One input, unless it is the same array as last time and cannot change (empty, frozen)."""
    if core.constants.get(name) is value:
        return
    setattr(core.inputs, name, value)
    core.constants[name] = value if value.size == 0 or not value.flags.writeable else None


_EMPTY = np.zeros(0)


def hybrid_output(e: Any, force_desired: np.ndarray, x_desired: np.ndarray) -> HybridOutput:
    """The [`HybridOutput`][] of the core's ``Evaluation`` ``e`` (its arrays are this call's)."""
    return HybridOutput(
        tau=e.tau,
        state_rate=e.state_rate,
        r=e.r,
        qr_dot=e.qr_dot,
        qr_ddot=e.qr_ddot,
        h_hat=e.h_hat,
        force_desired=force_desired,
        x=e.x,
        x_desired=x_desired,
        condition=e.condition,
        damping=e.damping,
        nullspace_error=e.nullspace_error,
        saturated=e.saturated,
    )


def references(core: CoreController, ctrl: HybridController, times: np.ndarray) -> Any:
    """The core's ``References`` at ``times``: the soft start, ``Fd`` and ``xd`` with rates."""
    rows = [ctrl.references(float(t)) for t in times]
    out = core.lib.References()
    out.t = np.asarray(times, dtype=float)
    out.s = np.array([ramp[0] for _, _, ramp in rows])
    out.s_dot = np.array([ramp[1] for _, _, ramp in rows])
    for name, i, j in _REFERENCE_PARTS:
        setattr(out, name, np.array([row[i][j] for row in rows]).reshape(len(rows), -1))
    return out


#: The references' parts: their name, and where ``references(t)`` gives them.
_REFERENCE_PARTS = (
    ("fd", 0, 0),
    ("fd_rate", 0, 1),
    ("fd_accel", 0, 2),
    ("xd", 1, 0),
    ("xd_rate", 1, 1),
    ("xd_accel", 1, 2),
)


def own_step(ctrl: HybridController) -> bool:
    """Whether a subclass steps or evaluates its own way (a loop in the core would skip it)."""
    from hybridnn.control.hybrid import HybridController

    kind = type(ctrl)
    return kind.step is not HybridController.step or kind.evaluate is not HybridController.evaluate


def continuous_step(
    ctrl: HybridController,
    core: CoreController,
    plant: Any,
    q: np.ndarray,
    v: np.ndarray,
    step: tuple[float, float],
    offsets: np.ndarray,
    measured_wrench: bool,
) -> tuple[HybridOutput, np.ndarray, np.ndarray]:
    """One continuous-time RK4 step of ``plant`` (its core) and ``ctrl`` in C++.

    ``step``: ``(t, h)``; ``offsets``: the surface's at ``t``, ``t + h/2``, ``t + h``. Returns
    the first stage's record and ``(q, q')`` at the end (the weights are stepped in place).
    """
    t, h = step
    refs = references(core, ctrl, np.array([t, t + 0.5 * h, t + h]))
    first, q_end, v_end = core.native.continuous_step(
        plant.native,
        q,
        v,
        h,
        refs,
        offsets,
        ctrl.touch.armed,
        ctrl.integral.value,
        measured_wrench,
    )
    return hybrid_output(first, np.array(refs.fd[0]), np.array(refs.xd[0])), q_end, v_end
