"""A tool below a wrist force/torque sensor: its mass and centre of mass from static readings.

At rest and out of contact, a sensor mounted in frame ``S`` reads the tool's weight and the
sensor's own offset, in ``S``'s axes:

    f = m g_S + f0,    tau = c x (m g_S) + tau0,    g_S = R^T g

(``R`` the sensor frame's rotation in the world, ``g`` gravity, ``c`` the centre of mass in
``S``). Both are linear in the unknowns, ``(m, f0)`` and ``(m c, tau0)``:
[`identify_tool`][] solves them by least squares from readings at a few postures (at
least three with independent ``g_S`` for the torques), and says how well they fit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hybridnn.exceptions import ConfigurationError


@dataclass(frozen=True)
class ToolEstimate:
    """What [`identify_tool`][] found.

    Attributes:
        mass: The tool's mass [kg].
        com: Its centre of mass in the sensor frame [m] ``(3,)``.
        force_offset: The sensor's force offset ``f0`` [N] ``(3,)``.
        torque_offset: Its torque offset ``tau0`` [N m] ``(3,)``.
        force_residual: RMS of the readings' force less the fit's [N].
        torque_residual: RMS of the torques less the fit's [N m].
    """

    mass: float
    com: np.ndarray
    force_offset: np.ndarray
    torque_offset: np.ndarray
    force_residual: float
    torque_residual: float


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def identify_tool(
    rotations: Sequence[npt.ArrayLike],
    wrenches: Sequence[npt.ArrayLike],
    gravity: npt.ArrayLike = (0.0, 0.0, -9.81),
) -> ToolEstimate:
    """The tool's mass and centre of mass, and the sensor's offsets, by least squares.

    Args:
        rotations: The sensor frame's rotation in the world at each static posture.
        wrenches: The sensor's reading there, ``(force, torque)`` in its own axes ``(6,)``.
        gravity: Gravity in the world [m/s^2].

    Raises:
        ConfigurationError: for fewer than three postures, readings that do not match
            the rotations, or postures whose gravity directions do not span space (the
            centre of mass is then not determined).
    """
    R = [np.asarray(r, dtype=float).reshape(3, 3) for r in rotations]
    w = np.asarray(wrenches, dtype=float)
    if len(R) < 3 or w.shape != (len(R), 6):
        raise ConfigurationError(
            f"need at least 3 postures, each a rotation and a (6,) wrench; got {len(R)} "
            f"rotations and wrenches of shape {w.shape}",
            param="wrenches",
        )
    g = np.asarray(gravity, dtype=float)
    g_s = np.array([r.T @ g for r in R])  # gravity in the sensor frame, per posture
    if np.linalg.matrix_rank(g_s, tol=1e-3 * np.linalg.norm(g)) < 3:
        raise ConfigurationError(
            "the postures' gravity directions in the sensor frame do not span space: tilt "
            "the tool about two more axes",
            param="rotations",
        )
    eye = np.eye(3)
    # f = m g_S + f0: rows [g_S, I] against [m, f0].
    A_f = np.vstack([np.hstack([gs[:, None], eye]) for gs in g_s])
    x_f, *_ = np.linalg.lstsq(A_f, w[:, :3].ravel(), rcond=None)
    # tau = (m c) x g_S + tau0 = -[g_S]x (m c) + tau0: rows [-[g_S]x, I] against [m c, tau0].
    A_t = np.vstack([np.hstack([-_skew(gs), eye]) for gs in g_s])
    x_t, *_ = np.linalg.lstsq(A_t, w[:, 3:].ravel(), rcond=None)
    mass = float(x_f[0])
    if not mass > 0.0:
        raise ConfigurationError(
            f"the fit gives a mass of {mass:.3g} kg: are the readings in the sensor's own axes?",
            param="wrenches",
        )
    return ToolEstimate(
        mass=mass,
        com=x_t[:3] / mass,
        force_offset=x_f[1:],
        torque_offset=x_t[3:],
        force_residual=float(np.sqrt(np.mean((A_f @ x_f - w[:, :3].ravel()) ** 2))),
        torque_residual=float(np.sqrt(np.mean((A_t @ x_t - w[:, 3:].ravel()) ** 2))),
    )


def tool_wrench(
    rotation: npt.ArrayLike, mass: float, com: npt.ArrayLike, gravity: npt.ArrayLike
) -> np.ndarray:
    """The static wrench a tool's weight puts on the sensor, in its axes ``(6,)``."""
    g_s = np.asarray(rotation, dtype=float).reshape(3, 3).T @ np.asarray(gravity, dtype=float)
    f = mass * g_s
    return np.concatenate([f, np.cross(np.asarray(com, dtype=float), f)])
