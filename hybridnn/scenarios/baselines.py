"""The controllers the library registers (``[controller] type``): the paper's and two baselines.

Each builder takes a [`ControllerContext`][]. The
baselines compensate gravity with the nominal model the scenario gives the paper's
controller, so a comparison differs in the control law only.
"""

from __future__ import annotations

from hybridnn.control.hybrid import HybridController
from hybridnn.control.impedance import ImpedanceController
from hybridnn.control.interface import Controller
from hybridnn.control.raibert_craig import RaibertCraigController
from hybridnn.scenarios.registry import ControllerContext


def hybrid(ctx: ControllerContext) -> HybridController:
    """``"hybridnn"``: the paper's hybrid controller (Eq. 28), as the scenario sets it."""
    return ctx.hybrid


def _cartesian(
    cls: type[RaibertCraigController] | type[ImpedanceController], ctx: ControllerContext
) -> Controller:
    """A Cartesian baseline on the context's task, its gravity from the nominal model."""
    return cls(
        ctx.robot.copy(),
        ctx.surface,
        ctx.force,
        ctx.motion,
        ctx.nominal,
        ctx.q0,
        period=ctx.period,
        orientation=ctx.orientation,
    )


def raibert_craig(ctx: ControllerContext) -> Controller:
    """``"raibert-craig"``: selection-matrix hybrid control with a PI force loop."""
    return _cartesian(RaibertCraigController, ctx)


def impedance(ctx: ControllerContext) -> Controller:
    """``"impedance"``: Cartesian impedance control, the force from a set-point into the surface."""
    return _cartesian(ImpedanceController, ctx)
