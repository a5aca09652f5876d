"""The controllers the library registers (``[controller] type``): the paper's, baselines, anchors.

Each builder takes a [`ControllerContext`][]. The two textbook baselines and the anchor
laws ported from the force controllers people use
(`hybridnn.control.anchors`: ``admittance``, ``fzi-force``,
``fzi-compliance``, ``franka-force``, ``osc``) compensate gravity with the nominal model
the scenario gives the paper's controller, so a comparison differs in the control law only.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from hybridnn.control.anchors.admittance import AdmittanceController
from hybridnn.control.anchors.base import AnchorController
from hybridnn.control.anchors.franka_force import FrankaForceController
from hybridnn.control.anchors.fzi_compliance import CartesianComplianceController
from hybridnn.control.anchors.fzi_force import CartesianForceController
from hybridnn.control.anchors.osc import OperationalSpaceController
from hybridnn.control.envelope import Envelope
from hybridnn.control.hybrid import HybridController
from hybridnn.control.impedance import ImpedanceController
from hybridnn.control.interface import Controller
from hybridnn.control.raibert_craig import RaibertCraigController
from hybridnn.scenarios.registry import ControllerContext


def hybrid(ctx: ControllerContext) -> HybridController:
    """``"hybridnn"``: the paper's hybrid controller (Eq. 28), as the scenario sets it."""
    return ctx.hybrid


def task_controller(
    cls: Callable[..., Controller], ctx: ControllerContext, **settings: Any
) -> Controller:
    """A controller on the context's task, with the law's own ``settings``.

    The arm (a copy), surface, force, path, nominal model, start, period and tool rotation
    are the context's, so every registered law is built on the same task.
    """
    return cls(
        ctx.robot.copy(),
        ctx.surface,
        ctx.force,
        ctx.motion,
        ctx.nominal,
        ctx.q0,
        period=ctx.period,
        orientation=ctx.orientation,
        **settings,
    )


def _cartesian(
    cls: type[RaibertCraigController] | type[ImpedanceController], ctx: ControllerContext
) -> Controller:
    """A Cartesian baseline on the context's task, its gravity from the nominal model.

    It runs in the scenario's own start and safety envelope (the paper controller's soft
    start, touch cap and limits), so a run of it compares laws, not starts.
    """
    return task_controller(cls, ctx, envelope=Envelope.of(ctx.hybrid))


def raibert_craig(ctx: ControllerContext) -> Controller:
    """``"raibert-craig"``: selection-matrix hybrid control with a PI force loop."""
    return _cartesian(RaibertCraigController, ctx)


def impedance(ctx: ControllerContext) -> Controller:
    """``"impedance"``: Cartesian impedance control, the force from a set-point into the surface."""
    return _cartesian(ImpedanceController, ctx)


def _anchor(cls: type[AnchorController], ctx: ControllerContext) -> Controller:
    """An anchor law on the context's task, its gravity (and inertia) from the nominal model."""
    return task_controller(cls, ctx)


def admittance(ctx: ControllerContext) -> Controller:
    """``"admittance"``: ros2_controllers' admittance controller on a joint loop."""
    return _anchor(AdmittanceController, ctx)


def fzi_force(ctx: ControllerContext) -> Controller:
    """``"fzi-force"``: the FZI cartesian force controller on its forward-dynamics solver."""
    return _anchor(CartesianForceController, ctx)


def fzi_compliance(ctx: ControllerContext) -> Controller:
    """``"fzi-compliance"``: the FZI cartesian compliance controller (a spring to the path)."""
    return _anchor(CartesianComplianceController, ctx)


def franka_force(ctx: ControllerContext) -> Controller:
    """``"franka-force"``: libfranka's PI force example over the nominal gravity."""
    return _anchor(FrankaForceController, ctx)


def osc(ctx: ControllerContext) -> Controller:
    """``"osc"``: Isaac Lab's operational-space controller, motion and wrench axes."""
    return _anchor(OperationalSpaceController, ctx)
