"""The simulations of Sec. 5 of the paper on its two-link arm.

Six cases, 15 s each, ``lambda = 100``, ``Kd = 200 I``, the wall ``x1 = 0.61 m`` with
stiffness ``1e4 N/m``, ``x2d = 0.5 (1 - exp(-t))``:

========== ==================== ==========================
case       compensator          desired force
========== ==================== ==========================
known      true model           20 N
incorrect  wrong model (m, l)   20 N
nn         network alone        20 N
nominal-nn wrong model + network 20 N
varying-known  true model       20 (1 - 0.5 sin t) N
varying-nn network alone        20 (1 - 0.5 sin t) N
========== ==================== ==========================

The arm starts at rest with its tip on the wall at ``x = (0.61, 0)``, elbow down
(``q2 > 0``: ``q = (-0.787, 1.574) rad``), or ``start_offset`` metres off the wall.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hybridnn.control.hybrid import USES_NETWORK, USES_NOMINAL, Compensator, HybridController
from hybridnn.control.network import Network
from hybridnn.control.references import ExponentialApproach, Sinusoid, constant
from hybridnn.exceptions import ConfigurationError
from hybridnn.model.arms import (
    PAPER_INCORRECT_LENGTHS,
    PAPER_INCORRECT_MASSES,
    PAPER_LENGTHS,
    two_link_planar,
)
from hybridnn.model.surface import PlaneSurface
from hybridnn.simulation.loop import Mode, simulate
from hybridnn.simulation.plant import PinocchioPlant
from hybridnn.simulation.trajectory import Trajectory

WALL_X = 0.61  # [m]
STIFFNESS = 1e4  # [N/m]
FORCE = 20.0  # [N]
LAMBDA = 100.0  # [1/s]
KD = 200.0  # [N m s/rad]
DURATION = 15.0  # [s]


@dataclass(frozen=True)
class PaperCase:
    """One simulation of Sec. 5.

    Attributes:
        name: Case name.
        compensator: Compensator of the controller.
        varying: Desired force ``20 (1 - 0.5 sin t)`` instead of 20 N.
        title: Description used in figure titles.
    """

    name: str
    compensator: Compensator
    varying: bool = False
    title: str = ""


CASES: dict[str, PaperCase] = {
    c.name: c
    for c in (
        PaperCase("known", "known", title="known dynamics"),
        PaperCase("incorrect", "nominal", title="incorrect dynamics"),
        PaperCase("nn", "nn", title="NN learned dynamics"),
        PaperCase("nominal-nn", "nominal-nn", title="incorrect model + NN"),
        PaperCase("varying-known", "known", varying=True, title="known dynamics, varying force"),
        PaperCase("varying-nn", "nn", varying=True, title="NN learned dynamics, varying force"),
    )
}


def start_configuration(x: float = WALL_X, y: float = 0.0) -> np.ndarray:
    """Elbow-down (``q2 > 0``) inverse kinematics of the paper's arm for tip ``(x, y)``.

    Raises:
        ConfigurationError: if the point is out of reach.
    """
    l1, l2 = PAPER_LENGTHS
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    if abs(c2) > 1:
        raise ConfigurationError(f"point ({x}, {y}) is out of the arm's reach {l1 + l2} m")
    q2 = float(np.arccos(c2))
    q1 = float(np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2)))
    return np.array([q1, q2])


#: What the paper's Sec. 5 runs that the library's defaults change: its start (r(0) =
#: -qr'(0), zero network weights), its law at the touch, no torque or rate limits.
PAPER_LAW: dict[str, Any] = {
    "soft_start": 0.0,
    "held_torque": None,
    "touch_speed": None,
    "force_integral": None,
    "torque_limit": None,
    "torque_rate_limit": None,
}


def build_case(
    name: str, *, start_offset: float = 0.0, period: float = 1e-3, **controller_kwargs: Any
) -> tuple[PinocchioPlant, HybridController, np.ndarray]:
    """The plant, the controller and the start configuration of a paper case.

    Args:
        name: One of [`CASES`][].
        start_offset: Distance of the start point from the wall [m] (0: on the wall).
        period: Control period [s].
        **controller_kwargs: Overrides for [`HybridController`][] (e.g. ``network``).

    Raises:
        ConfigurationError: for an unknown case.
    """
    if name not in CASES:
        raise ConfigurationError(f"unknown case {name!r}; valid: {', '.join(CASES)}")
    case = CASES[name]
    robot = two_link_planar()
    wall = PlaneSurface([WALL_X, 0.0], [1.0, 0.0], STIFFNESS)
    force = Sinusoid(FORCE, -0.5 * FORCE, 1.0) if case.varying else constant(FORCE)
    x0 = WALL_X - start_offset
    motion = ExponentialApproach([x0, 0.0], [x0, 0.5], 1.0)
    nominal = None
    if case.compensator in USES_NOMINAL:
        nominal = two_link_planar(PAPER_INCORRECT_MASSES, PAPER_INCORRECT_LENGTHS)
    kwargs: dict[str, Any] = dict(
        compensator=case.compensator,
        nominal=nominal,
        lam=LAMBDA,
        kd=KD,
        period=period,
        **PAPER_LAW,
    )
    if case.compensator in USES_NETWORK:  # the paper's: 5 hidden units, Fw = Gv = 100 I, zero
        kwargs["network"] = Network(2 * robot.nv + robot.nq + wall.p, robot.nv)
    kwargs.update(controller_kwargs)
    ctrl = HybridController(robot, wall, force, motion, **kwargs)
    return PinocchioPlant(robot, wall), ctrl, start_configuration(x0, 0.0)


def run_case(
    name: str,
    *,
    duration: float = DURATION,
    dt: float = 1e-3,
    mode: Mode = "continuous",
    start_offset: float = 0.0,
    progress: bool = False,
    callback: Any = None,
    **controller_kwargs: Any,
) -> Trajectory:
    """Simulate one paper case and return its trajectory (``meta["case"] = name``)."""
    plant, ctrl, q0 = build_case(name, start_offset=start_offset, period=dt, **controller_kwargs)
    meta = {"case": name, "start_offset": start_offset, "title": CASES[name].title}
    return simulate(
        plant, ctrl, duration, q0, dt=dt, mode=mode, progress=progress, callback=callback, meta=meta
    )
