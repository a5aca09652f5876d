"""libfranka's force-control example: a PI on the joint torques that render a normal force.

Ported from frankaemika/libfranka, ``examples/force_control.cpp``:

``tau_d = J^T F_d``, ``tau_ext = tau_measured - gravity - tau_ext(0)``,
``I <- I + T (tau_d - tau_ext)``, ``tau = tau_d + k_p (tau_d - tau_ext) + k_i I``,

with ``k_p = 1``, ``k_i = 2`` [1/s], on the robot's own gravity compensation (the Franka
adds it under the torque interface; here the nominal model's ``G(q)`` is added). The
desired force is smoothed toward its target each period, ``F_d <- g F_target +
(1 - g) F_d`` with ``filter_gain`` ``g = 0.001`` (a 1 s time constant at 1 kHz): the
example filters the target it renders, not the wrench estimate. The run stops, as the
example aborts, once the tool is more than 1 cm from where it started.

Two differences, both from the interface: the example renders ``-9.81 m`` N along the base's
z (a target mass ``m`` of 1 kg); here ``F_d`` is ``Fd`` along the surface normals. And
its external-torque estimate comes from the joint torque sensors (``tau_J - G``, which is
``J^T w`` at rest); here it is ``J^T w`` from the measured wrench ``w``, less its value at
the first step, as the example removes its sensor's bias.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hybridnn._checks import positive
from hybridnn.control.anchors.base import AnchorController, AnchorOutput
from hybridnn.control.interface import ControlOutput, Measurement


class FrankaForceController(AnchorController):
    """libfranka's PI force controller in joint torques (see the module).

    Extra args (keywords), the example's values:
        k_p: Proportional gain (1).
        k_i: Integral gain [1/s] (2).
        filter_gain: The desired force's smoothing per period (0.001).
        max_travel: Distance from the start at which the run stops [m] (0.01; None: never).

    Its state: the torque-error integral ``(nv,)`` [N m s] and the smoothed desired force
    ``(p,)`` [N], which starts at zero as the example's ``desired_mass`` does.
    """

    name = "franka-force"

    def __init__(
        self,
        *args: Any,
        k_p: float = 1.0,
        k_i: float = 2.0,
        filter_gain: float = 0.001,
        max_travel: float | None = 0.01,
        **kwargs: Any,
    ) -> None:
        """See [`AnchorController`][hybridnn.control.anchors.base.AnchorController]."""
        super().__init__(*args, **kwargs)
        self.k_p = positive(k_p, "k_p", allow_zero=True)
        self.k_i = positive(k_i, "k_i", allow_zero=True)
        self.filter_gain = positive(filter_gain, "filter_gain")
        self.max_travel = None if max_travel is None else positive(max_travel, "max_travel")
        self.start = self.robot.terms(self.q0, np.zeros(self.nv)).position.copy()
        self._bias: np.ndarray | None = None
        self._fault = ""
        self.reset_state()

    def initial_state(self) -> np.ndarray:
        """The integral and the smoothed desired force, zero."""
        return np.zeros(self.nv + self.p)

    def reset_state(self) -> None:
        """The integral and the desired force to zero; the bias taken again at the next step."""
        super().reset_state()
        self._bias = None

    def evaluate(self, measurement: Measurement) -> AnchorOutput:
        """The command and the state's rate at the measured state."""
        t, q, v = measurement.t, measurement.q, measurement.v
        T = self.period
        integral, f_des = self._state[: self.nv], self._state[self.nv :]
        terms = self.terms(q, v)
        J = terms.J
        tau_ext = J.T @ self.wrench(measurement)
        if self._bias is None:  # the example's initial_tau_ext
            self._bias = tau_ext.copy()
        tau_ext = tau_ext - self._bias
        tau_d = J.T @ self.desired_wrench(f_des)
        err = tau_d - tau_ext
        integral_new = integral + T * err  # the example integrates before it commands
        gravity = self.nominal.terms(q, np.zeros(self.nv)).G
        tau = tau_d + self.k_p * err + self.k_i * integral_new + gravity
        target = self.force_ref(t).value
        f_rate = self.filter_gain * (target - f_des) / T
        self._fault = self.travel_fault(terms.position)
        rate = np.concatenate([err, f_rate])
        # The scenario's Fd and path are reported: the errors are the task's (the example
        # has no path, and its smoothed target is its own).
        xd = self.motion_ref(t)
        return self.output(terms, tau, target, xd, state_rate=rate, fault=self._fault)

    def travel_fault(self, position: np.ndarray) -> str:
        """The example's abort: the tool more than ``max_travel`` from its start (else empty)."""
        if self.max_travel is None:
            return ""
        moved = float(np.linalg.norm(position - self.start))
        if moved <= self.max_travel:
            return ""
        return (
            f"franka-force: the tool is {1e3 * moved:.1f} mm from its start (the example "
            f"aborts beyond {1e3 * self.max_travel:g} mm)"
        )

    def step(self, measurement: Measurement) -> ControlOutput:
        """One sampled step; the example's abort kept past the sensor guard's fault."""
        out = super().step(measurement)
        out.fault = out.fault or self._fault
        return out
