"""The hybrid controller's compiled evaluation: which controllers the core takes, and how.

[`HybridController`][hybridnn.control.hybrid.HybridController] evaluates by one call of the
compiled core ([`hybridnn.core.controller`][]) when it is built and the controller is one
it computes: a surface of planes as the controller knows it (not a curved one, whose
``K`` moves with the tool, nor an estimated normal), a model that is a
[`RobotModel`][hybridnn.model.robot.RobotModel] (or none). Otherwise, or with
``HYBRIDNN_CORE=0``, the Python path (the same arithmetic, tested equal to 1e-12) runs.

The core takes the controller's settings when it is made, and each evaluation brings it up
to date ([`current_core`][hybridnn.control.compiled.current_core]): the reference gains a
subclass moves each step are handed over again, a network put in since is bound, and a
setting put in since (``Kd``, ``lam``, the limits, the posture, the joint friction, the
damping: a new object or value on the controller) makes a new core. An array changed in
place (``ctrl.Kd[0, 0] = 5``) is not seen: put a new one in.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from hybridnn.control.normal_estimate import EstimatedNormal
from hybridnn.control.shaping import FREE_GAP
from hybridnn.core import load, say_missing
from hybridnn.core.controller import CoreController
from hybridnn.model.robot import RobotModel

if TYPE_CHECKING:
    from hybridnn.control.hybrid import HybridController

_NONE = np.zeros(0)


def compiled_controller(ctrl: HybridController) -> CoreController | None:
    """The core's evaluation of ``ctrl`` (its settings handed over), or None: Python's."""
    lib = load()
    if lib is None:
        say_missing()  # once per process (not with HYBRIDNN_CORE=0)
        return None
    if ctrl.moving is not None or isinstance(ctrl.surface, EstimatedNormal):
        return None
    model = {"known": ctrl.robot, "nn": None}.get(ctrl.compensator, ctrl.nominal)
    if model is not None and not isinstance(model, RobotModel):
        return None  # a closed-form model: Python's
    robot, gains, lim = ctrl.robot, ctrl.gains, ctrl.limits
    friction = ctrl.joint_friction
    settings: dict[str, Any] = {
        "K": gains.K,
        "K_plus": gains.K_plus,
        "K_minus": gains.K_minus,
        "lam": gains.lam,
        "threshold": gains.threshold,
        "max_damping": gains.max_damping,
        "offsets": gains.offsets,
        "touch_speed": gains.touch_speed,
        "braking": gains.braking,
        "ki": gains.ki,
        "normals": ctrl.force_directions,
        "Kd": ctrl.Kd,
        "torque_limit": _NONE if lim.torque_limit is None else lim.torque_limit,
        "max_change": _NONE
        if lim.torque_rate_limit is None
        else lim.torque_rate_limit * ctrl.period,
        "orientation": ctrl.orientation is not None,
        "moving": ctrl.orientation is not None and ctrl.orientation_ref is not None,
        "posture": ctrl.posture_gain > 0.0,
        "integral": ctrl.integral.value.size > 0,
        # A step's records and the posture, for the core's own loops (run_compiled, continuous).
        "period": ctrl.period,
        "posture_gain": ctrl.posture_gain,
        "rest": ctrl.rest_posture,
        "free_gap": FREE_GAP,
        "release": ctrl.touch.release,
        "band": ctrl.integral.band,
        "bound": ctrl.integral.bound,
        "Rd": _NONE if ctrl.orientation is None else ctrl.orientation,
    }
    if friction is not None:
        for name in ("joint_damping", "joint_coulomb"):
            value = getattr(friction, name)
            settings[name] = _NONE if value is None else value
        settings["joint_slip"] = friction.joint_slip_speed
    nx = 2 if robot.task == "planar" else 3
    core = CoreController(
        lib,
        robot.model,
        None if model is None else model.model,
        robot.frame_id,
        robot.m,
        nx,
        ctrl.surface.p,
        settings,
    )
    core.bind(ctrl.network)
    core.gains, core.key = ctrl.gains, settings_key(ctrl)
    return core


def settings_key(ctrl: HybridController) -> tuple[Any, ...]:
    """What the core copied of the controller beyond its gains and network, by identity."""
    lim = ctrl.limits
    return (
        id(ctrl.Kd),
        ctrl.lam,
        ctrl.damping,
        ctrl.posture_gain,
        id(ctrl.rest_posture),
        id(lim.torque_limit),
        id(lim.torque_rate_limit),
        ctrl.joint_friction,
        ctrl.period,
        id(ctrl.orientation),
        ctrl.orientation_ref is None,
        id(ctrl.force_directions),
    )


def current_core(ctrl: HybridController, core: CoreController) -> CoreController:
    """``core`` brought up to ``ctrl``'s settings: the gains and network again, or a new core."""
    if core.key != settings_key(ctrl):
        fresh = compiled_controller(ctrl)
        if fresh is not None:
            ctrl.core = core = fresh
    if core.network is not ctrl.network:
        core.bind(ctrl.network)
    if core.gains is not ctrl.gains:
        sync_gains(core, ctrl)
    return core


def sync_gains(core: CoreController, ctrl: HybridController) -> None:
    """Hand over the gains that moved since (``K``, ``K+``, ``K-``, the normals)."""
    g = ctrl.gains
    for name, value in (("K", g.K), ("K_plus", g.K_plus), ("K_minus", g.K_minus)):
        core.set(name, value)
    core.set("normals", ctrl.force_directions)
    core.gains = g


def reference_row(ctrl: HybridController, t: float) -> np.ndarray:
    """The references at ``t`` as the core's loops take them: ``t, s, s', Fd..., xd...``."""
    fd, xd, ramp = ctrl.references(t)
    return np.concatenate([[t, *ramp], *fd, *xd])


def reference_values(rows: np.ndarray, p: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, Fd, xd)`` of `reference_row`'s rows ``(N, 3 + 3 p + 3 nx)``, copied."""
    nx = (rows.shape[1] - 3) // 3 - p
    return rows[:, 0].copy(), rows[:, 3 : 3 + p].copy(), rows[:, 3 + 3 * p : 3 + 3 * p + nx].copy()


def own_step(ctrl: HybridController) -> bool:
    """Whether a subclass steps or evaluates its own way (a loop in the core would skip it)."""
    from hybridnn.control.hybrid import HybridController

    kind = type(ctrl)
    return kind.step is not HybridController.step or kind.evaluate is not HybridController.evaluate
