"""Isaac Lab's operational-space controller with motion axes and a wrench axis.

Ported from isaac-sim/IsaacLab, ``source/isaaclab/isaaclab/controllers/operational_space.py``
(``OperationalSpaceController.compute``, as written out in Isaac Lab itself at commit
2860b3833a25; later versions hand the same law to Newton's controller) and
``operational_space_cfg.py`` (its defaults), set up as its tutorial
``scripts/tutorials/05_controllers/run_osc.py`` sets it for pressing on a wall
(``pose_abs`` and ``wrench_abs`` targets, inertial decoupling, the force's P gain 0.1 on the
wrench axis, the motion on the other axes, null-space control toward the middle of the
joint ranges):

- motion: ``a = Kp e - Kd x'`` on the motion axes (``e`` target minus current pose; the
  target "is assumed to be stationary", so its rate is not fed forward),
  ``Kd = 2 zeta sqrt(Kp)``, decoupled by the task inertia ``Lambda = (J M^-1 J^T)^-1``:
  ``tau_m = J^T S_m Lambda a``;
- force: ``W = W_d + K_f (W_d - W_meas)`` on the wrench axes, the moments open loop:
  ``tau_f = J^T S_f W``;
- gravity: ``G_nominal(q)`` (the configuration's ``gravity_compensation``; the tutorial
  turns gravity off in its simulator instead);
- null space (a redundant arm only, as the source refuses it otherwise):
  ``tau_n = (I - J^T Lambda J M^-1) M (k_n (q_c - q) - d_n q')``, ``d_n = 2 zeta_n sqrt(k_n)``.

Here the wrench axes are the surface normals (``S_f = N^T (N N^T)^-1 N``) and the motion
axes the rest; ``M`` and ``G`` are the nominal model's. Along the normal the law has no
damping of its own: the tutorial's simulator supplies it at the contact.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hybridnn._checks import positive
from hybridnn.control.anchors.base import AnchorController, AnchorOutput
from hybridnn.control.interface import Measurement


class OperationalSpaceController(AnchorController):
    """Isaac Lab's OSC: motion on the tangent axes, a wrench on the normals (see the module).

    Extra args (keywords), the configuration's defaults and the tutorial's choices:
        motion_stiffness: ``Kp`` on the motion axes [1/s^2] (the configuration's 100).
        motion_damping_ratio: ``zeta`` (1).
        wrench_stiffness: ``K_f`` on the wrench axes (the tutorial's 0.1).
        nullspace_stiffness: ``k_n`` [1/s^2] (10).
        nullspace_damping_ratio: ``zeta_n`` (1).
    """

    name = "osc"

    def __init__(
        self,
        *args: Any,
        motion_stiffness: float = 100.0,
        motion_damping_ratio: float = 1.0,
        wrench_stiffness: float = 0.1,
        nullspace_stiffness: float = 10.0,
        nullspace_damping_ratio: float = 1.0,
        **kwargs: Any,
    ) -> None:
        """See [`AnchorController`][hybridnn.control.anchors.base.AnchorController]."""
        super().__init__(*args, **kwargs)
        kp = positive(motion_stiffness, "motion_stiffness", allow_zero=True)
        zeta = positive(motion_damping_ratio, "motion_damping_ratio", allow_zero=True)
        self.kp, self.kd = kp, 2.0 * np.sqrt(kp) * zeta
        self.kf = positive(wrench_stiffness, "wrench_stiffness", allow_zero=True)
        kn = positive(nullspace_stiffness, "nullspace_stiffness", allow_zero=True)
        zn = positive(nullspace_damping_ratio, "nullspace_damping_ratio", allow_zero=True)
        self.kn, self.dn = kn, 2.0 * np.sqrt(kn) * zn
        self.redundant = self.nv > self.m
        lo, hi = self.robot.lower_limits, self.robot.upper_limits
        finite = np.isfinite(lo) & np.isfinite(hi) & (self.robot.nq == self.robot.nv)
        # The tutorial's null-space target: the middle of the (soft) joint limits.
        self.joint_centers = np.where(finite, 0.5 * (lo + hi), self.q0)

    def evaluate(self, measurement: Measurement) -> AnchorOutput:
        """The command at the measured state (the law has no state)."""
        t, q, v = measurement.t, measurement.q, measurement.v
        terms = self.terms(q, v)
        J = terms.J
        nominal = self.nominal.terms(q, v)
        M = nominal.M
        MinvJt = np.linalg.solve(M, J.T)
        Lam = np.linalg.inv(J @ MinvJt)
        xd = self.motion_ref(t)
        e = self.pose_error(terms.position, terms.rotation, xd.value, self.orientation)
        acc = self.P @ (self.kp * e - self.kd * (J @ v))
        tau = J.T @ (self.P @ (Lam @ acc))
        fd = self.force_ref(t).value
        W_d = self.desired_wrench(fd)
        W_meas = W_d.copy()
        W_meas[: self.nx] = self.wrench(measurement)[: self.nx]  # forces measured, moments not
        tau += J.T @ (self.S @ (W_d + self.kf * (W_d - W_meas)))
        tau += nominal.G
        if self.redundant:
            projector_t = np.eye(self.nv) - J.T @ Lam @ MinvJt.T
            null_acc = self.kn * self.robot.difference(q, self.joint_centers) - self.dn * v
            tau += projector_t @ (M @ null_acc)
        return self.output(terms, tau, fd, xd)
