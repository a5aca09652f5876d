"""hybridnn: neural-network hybrid force/position control for any arm.

The controller of Kumar, Panwar, Sukavanam, Sharma and Borm, "Neural Network Based
Hybrid Force/Position Control for Robot Manipulators", IJPEM 12(3), 2011, on
Pinocchio models of any URDF.
"""

from .closed_form import TwoLinkClosedForm
from .contact import PlaneSurface
from .controller import HybridController
from .exceptions import (
    ConfigurationError,
    HybridNNError,
    InvalidFrameError,
    InvalidJointError,
    RobotLoadError,
    ScenarioError,
    ShapeError,
    UnknownRobotError,
)
from .faults import Faults
from .network import Network
from .robot import RobotModel, RobotTerms
from .robots import perturb_urdf, perturbed, planar_chain, three_link_planar, two_link_planar
from .scenarios import load_scenario, run_scenario
from .simulation import Plant, simulate
from .trajectory import Trajectory

__version__ = "0.1.0"

__all__ = [
    "ConfigurationError",
    "Faults",
    "HybridController",
    "HybridNNError",
    "InvalidFrameError",
    "InvalidJointError",
    "Network",
    "PlaneSurface",
    "Plant",
    "RobotLoadError",
    "RobotModel",
    "RobotTerms",
    "ScenarioError",
    "ShapeError",
    "Trajectory",
    "TwoLinkClosedForm",
    "UnknownRobotError",
    "load_scenario",
    "perturb_urdf",
    "perturbed",
    "planar_chain",
    "run_scenario",
    "simulate",
    "three_link_planar",
    "two_link_planar",
]
