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
