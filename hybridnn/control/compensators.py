"""The model compensators of the hybrid controller (the paper's cases and the library's).

``"known"`` (the arm's own model), ``"nominal"`` (a model of one's own), ``"nn"`` (the
network alone, the paper's learned case) and ``"nominal-nn"`` (a nominal model plus the
network, the library's default), written once here.
"""

from __future__ import annotations

from typing import Literal, get_args

from hybridnn.exceptions import ConfigurationError
from hybridnn.model.robot import RobotModel
from hybridnn.model.terms import DynamicsModel

Compensator = Literal["known", "nominal", "nn", "nominal-nn"]
#: The compensators, and those that need a nominal model or a network.
COMPENSATORS: tuple[str, ...] = get_args(Compensator)
USES_NOMINAL = frozenset({"nominal", "nominal-nn"})
USES_NETWORK = frozenset({"nn", "nominal-nn"})


def nominal_model(
    compensator: str, nominal: DynamicsModel | None, robot: RobotModel
) -> DynamicsModel | None:
    """The nominal model a compensator uses: the URDF's for ``"nominal-nn"`` if none given.

    Raises:
        ConfigurationError: for an unknown compensator, or ``"nominal"`` without a model.
    """
    if compensator not in COMPENSATORS:
        raise ConfigurationError(
            f"unknown compensator {compensator!r}; valid: {', '.join(COMPENSATORS)}"
        )
    if compensator == "nominal" and nominal is None:
        raise ConfigurationError(f"compensator {compensator!r} needs a nominal model")
    return robot if compensator == "nominal-nn" and nominal is None else nominal
