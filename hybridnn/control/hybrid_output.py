"""What one step of the hybrid controller returns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybridnn.control.interface import ControlOutput


@dataclass(slots=True, kw_only=True)
class HybridOutput(ControlOutput):
    """One step of the hybrid controller: the common output and its own quantities.

    Attributes:
        r: Filtered error ``q' - qr'`` (Eq. 49) [rad/s].
        qr_dot: Reference joint velocity ``qr'`` [rad/s].
        qr_ddot: Its derivative ``qr''`` [rad/s^2].
        h_hat: The compensator's estimate of ``h`` [N m].
        condition: Condition number of ``J``.
        damping: Damping of the pseudo-inverse.
        nullspace_error: ``|J- (q' - qd')|`` [rad/s], zero for a non-redundant arm.

    ``state_rate`` holds the weight rates of Eq. (38), ``W'`` then ``V'`` (zero while a
    torque saturates).
    """

    r: np.ndarray
    qr_dot: np.ndarray
    qr_ddot: np.ndarray
    h_hat: np.ndarray
    condition: float
    damping: float
    nullspace_error: float = 0.0

    def diagnostics(self) -> dict[str, float | np.ndarray]:
        """``r``, the condition number and damping of ``J+``, the null-space error."""
        return {
            "r": self.r,
            "condition": self.condition,
            "damping": self.damping,
            "nullspace_error": self.nullspace_error,
        }


def step_output(
    buf: np.ndarray,
    nv: int,
    force_desired: np.ndarray,
    x_desired: np.ndarray,
    x: np.ndarray,
    condition: float,
    damping: float,
    nullspace_error: float,
    saturated: bool,
) -> HybridOutput:
    """The record of one step's buffer: ``qr'``, ``qr''``, ``r``, ``tau``, ``h_hat``, rates."""
    return HybridOutput(
        tau=buf[3 * nv : 4 * nv],
        state_rate=buf[5 * nv :],
        r=buf[2 * nv : 3 * nv],
        qr_dot=buf[:nv],
        qr_ddot=buf[nv : 2 * nv],
        h_hat=buf[4 * nv : 5 * nv],
        force_desired=force_desired,
        x=x,
        x_desired=x_desired,
        condition=condition,
        damping=damping,
        nullspace_error=nullspace_error,
        saturated=saturated,
    )
