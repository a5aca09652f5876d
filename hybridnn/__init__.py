"""hybridnn: neural-network hybrid force/position control for any arm.

The controller of Kumar, Panwar, Sukavanam, Sharma and Borm, "Neural Network Based
Hybrid Force/Position Control for Robot Manipulators", IJPEM 12(3), 2011, on
Pinocchio models of any URDF.
"""

from .closed_form import TwoLinkClosedForm
from .exceptions import (
    ConfigurationError,
    HybridNNError,
    InvalidFrameError,
    InvalidJointError,
    RobotLoadError,
    ScenarioError,
    ShapeError,
    SimulationDiverged,
    UnknownRobotError,
)
from .robot import RobotModel, RobotTerms
from .robots import perturb_urdf, perturbed, planar_chain, three_link_planar, two_link_planar

__version__ = "0.1.0"

__all__ = [
    "ConfigurationError",
    "HybridNNError",
    "InvalidFrameError",
    "InvalidJointError",
    "RobotLoadError",
    "RobotModel",
    "RobotTerms",
    "ScenarioError",
    "ShapeError",
    "SimulationDiverged",
    "TwoLinkClosedForm",
    "UnknownRobotError",
    "perturb_urdf",
    "perturbed",
    "planar_chain",
    "three_link_planar",
    "two_link_planar",
]
