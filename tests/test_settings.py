"""The hybrid controller's settings: one checked, frozen object, and every field in the core.

Both paths are made from [`ControllerSettings`][hybridnn.control.settings.ControllerSettings];
each field, changed, must reach the compiled core (it reports it back equal) and, where an
evaluation uses it, change the core's output exactly as it changes the Python path's.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hybridnn.control.hybrid import HybridController
from hybridnn.control.interface import Measurement
from hybridnn.control.references import Hold, constant
from hybridnn.control.settings import ControllerSettings
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.friction import Friction
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import PlaneSurface

FIELDS = [f.name for f in dataclasses.fields(ControllerSettings)]
#: The fields an evaluation reads; the others act in a loop's records (the touch latch's
#: release, the force integral's band and bound) and are checked as the core reports them.
EVALUATED = set(FIELDS) - {"release", "band", "bound"}
OUTPUTS = ("tau", "state_rate", "r", "qr_dot", "qr_ddot", "h_hat")
_PANDA: list[RobotModel] = []


def _panda() -> HybridController:
    """The panda in a pose task just off a plane, every setting in use (a redundant arm)."""
    if not _PANDA:
        _PANDA.append(
            RobotModel.from_example_robot_data(
                "panda",
                "panda_hand_tcp",
                "pose",
                locked_joints=["panda_finger_joint1", "panda_finger_joint2"],
            )
        )
    robot = _PANDA[0]
    q = robot.reference_configuration
    x, R, _ = robot.kinematics(q)
    surface = PlaneSurface(x + [0, 0, 0.001], [0, 0, -1.0], 1e4)
    return HybridController(
        robot,
        surface,
        constant(10.0),
        Hold(x),
        orientation=R,
        rest_posture=q,
        posture_gain=1.0,
        joint_friction=Friction(joint_damping=(0.1,) * 7, joint_coulomb=(0.2,) * 7),
        check_path=False,
    )


def _active(ctrl: HybridController) -> dict[str, object]:
    """Changes that put every term in use: damping, K's rates, torque and rate limits acting."""
    s = ctrl.settings
    rng = np.random.default_rng(4)
    return {
        "threshold": 10.0,  # always damped: max_damping acts
        "max_damping": 0.05,
        "K_plus_rate": 1e-3 * rng.standard_normal(s.K_plus.shape),
        "K_minus_rate": 1e-3 * rng.standard_normal(s.K_minus.shape),
        # joints 0, 2, 4, 6 cut by the torque limit, 1 and 3 by the rate limit, 5 free
        "torque_limit": np.array([0.55, 1e3, 0.55, 1e3, 0.55, 1e3, 0.55]),
        "torque_rate_limit": np.array([1e6, 100.0, 1e6, 100.0, 1e6, 1e6, 1e6]),
        "joint_slip": 1.0,  # the Coulomb friction's tanh not saturated
    }


def _changed(s: ControllerSettings, name: str) -> object:
    """Another value of the setting ``name`` (valid with the others)."""
    value = getattr(s, name)
    if isinstance(value, bool):
        return not value
    if isinstance(value, float):
        return 1.3 * value + 0.01
    rng = np.random.default_rng(abs(hash(name)) % 1000)
    if name == "orientation":
        import pinocchio as pin

        return pin.exp3(np.array([0.02, -0.01, 0.03])) @ value
    if name == "rest":
        return value + 0.05 * rng.standard_normal(value.shape)
    return value * (1.0 + 0.2 * rng.uniform(0.5, 1.0, value.shape))  # positive stays positive


def _measurements(ctrl: HybridController) -> list[Measurement]:
    """In contact without a wrench (``tau_e`` from the normals), and off it with one.

    Off the plane by more than 1 mm, where the touch cap brakes the approach.
    """
    rng = np.random.default_rng(11)
    out = []
    for force, wrench in ((6.0, None), (0.0, rng.standard_normal(6))):
        while True:
            q = ctrl.rest_posture + 0.05 * rng.standard_normal(ctrl.nq)
            gap = (
                ctrl.settings.offsets[0]
                - ctrl.force_directions[0, :3] @ ctrl.robot.kinematics(q)[0]
            )
            if force > 0.0 or gap > 1e-3:
                break
        v = 0.3 * rng.standard_normal(ctrl.nv)
        out.append(Measurement(0.3, q, v, np.array([force]), wrench))
    return out


def _outputs(ctrl: HybridController, ms: list[Measurement]) -> dict[str, np.ndarray]:
    """The rated evaluations (the torque-rate limit from a last command), by output."""
    ctrl.limits.record(np.full(ctrl.nv, 0.5))
    ctrl._rated = True  # noqa: SLF001 - the sampled step's limits, as step() sets them
    try:
        outs = [ctrl.evaluate(m) for m in ms]
    finally:
        ctrl._rated = False  # noqa: SLF001
    return {name: np.concatenate([getattr(o, name) for o in outs]) for name in OUTPUTS}


def test_the_settings_are_checked_and_frozen() -> None:
    """Frozen, arrays read-only; an unknown name lists the settings; a wrong shape is named."""
    s = _panda().settings
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.lam = 2.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        s.Kd[0, 0] = 1.0
    with pytest.raises(ConfigurationError, match="no controller setting 'lamda'; the settings: K,"):
        s.replace(lamda=2.0)
    with pytest.raises(ConfigurationError, match=r"K_plus must have shape \(6, 1\)"):
        s.replace(K_plus=np.zeros((6, 2)))
    with pytest.raises(ConfigurationError, match="lam must be finite and > 0"):
        s.replace(lam=0.0)
    with pytest.raises(ConfigurationError, match="ki > 0 goes with band and bound"):
        s.replace(ki=0.0)
    assert s.replace(lam=s.lam) == s and s.replace(lam=2 * s.lam) != s


def test_configure_makes_the_python_path_again() -> None:
    """``configure``: a new settings object; the gains, limits and properties follow it."""
    ctrl = _panda()
    first = ctrl.settings
    ctrl.configure(lam=2 * first.lam, torque_limit=np.full(7, 30.0))
    assert ctrl.settings is not first and ctrl.settings.lam == 2 * first.lam
    assert ctrl.lam == ctrl.gains.lam == 2 * first.lam
    np.testing.assert_array_equal(ctrl.limits.torque_limit, np.full(7, 30.0))
    ctrl.Kd = 3.0  # a property: the settings made again, checked
    np.testing.assert_array_equal(ctrl.settings.Kd, 3.0 * np.eye(7))
    with pytest.raises(ConfigurationError, match="no controller setting"):
        ctrl.configure(gain=1.0)


def test_the_core_takes_exactly_the_settings_fields(lib) -> None:
    """The core's settings struct has the dataclass's fields, no more, no fewer."""
    native = {n for n in dir(lib.ControllerSettings) if not n.startswith("_")}
    assert native == set(FIELDS)
    net = {n for n in dir(lib.NetworkSettings) if not n.startswith("_")}
    from hybridnn.control.network_kernels import NetworkKernel

    assert net == (set(NetworkKernel._fields) - {"W", "V"}) | {"max_norm"}


@pytest.mark.parametrize("name", FIELDS)
def test_every_setting_reaches_the_core(lib, name: str) -> None:
    """Each field changed: the core reports it back; an evaluation changes as Python's does."""
    ctrl = _panda()
    assert ctrl.core is not None
    ctrl.configure(**_active(ctrl))
    ms = _measurements(ctrl)
    ctrl.touch.armed[:] = 0.0  # in contact: no cap; off the plane: the approach's
    ctrl.integral.value[:] = 0.02
    before = _outputs(ctrl, ms)
    value = _changed(ctrl.settings, name)
    ctrl.configure(**{name: value})
    compiled = _outputs(ctrl, ms)
    reported = ctrl.core.native.settings  # the core's own copy of its settings
    np.testing.assert_allclose(
        np.asarray(getattr(reported, name)), np.asarray(value), rtol=0, atol=0
    )
    core = ctrl.core
    ctrl.core = None
    python = _outputs(ctrl, ms)
    ctrl.core = core
    for key in OUTPUTS:
        scale = max(float(np.abs(python[key]).max(initial=0.0)), 1e-12)
        np.testing.assert_allclose(
            compiled[key], python[key], rtol=0, atol=1e-12 * scale, err_msg=key
        )
    if name in EVALUATED:
        assert any(not np.allclose(compiled[k], before[k], rtol=1e-13, atol=0) for k in OUTPUTS), (
            name
        )


def test_the_network_settings_reach_the_core(lib) -> None:
    """The network's gains and norm bound: the core reports the network's own."""
    ctrl = _panda()
    assert ctrl.core is not None and ctrl.network is not None
    k, native = ctrl.network.kernel_settings, ctrl.core.native.network
    for name in set(k._fields) - {"W", "V"}:
        mine, theirs = np.asarray(getattr(k, name), dtype=float), np.asarray(getattr(native, name))
        if mine.size or theirs.size:
            np.testing.assert_array_equal(theirs, mine, err_msg=name)
    assert native.max_norm == (ctrl.network.max_norm or 0.0)
