"""hybridnn: neural-network hybrid force/position control for any arm.

The controller of Kumar, Panwar, Sukavanam, Sharma and Borm, "Neural Network Based
Hybrid Force/Position Control for Robot Manipulators", IJPEM 12(3), 2011, on
Pinocchio models of any URDF.
"""

from hybridnn.model.closed_form import TwoLinkClosedForm
from hybridnn.model.surface import PlaneSurface
from hybridnn.control.hybrid import HybridController
from hybridnn.exceptions import (
    ConfigurationError,
    HybridNNError,
    InvalidFrameError,
    InvalidJointError,
    RobotLoadError,
    ScenarioError,
    ShapeError,
    UnknownRobotError,
)
from hybridnn.simulation.faults import Faults
from hybridnn.control.network import Network
from hybridnn.model.robot import RobotModel, RobotTerms
from hybridnn.model.arms import perturb_urdf, perturbed, planar_chain, three_link_planar, two_link_planar
from hybridnn.scenarios.build import load_scenario, run_scenario
from hybridnn.simulation.loop import Plant, simulate
from hybridnn.simulation.trajectory import Trajectory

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
