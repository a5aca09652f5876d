"""hybridnn: neural-network hybrid force/position control for any arm.

The controller of Kumar, Panwar, Sukavanam, Sharma and Borm, "Neural Network Based
Hybrid Force/Position Control for Robot Manipulators", IJPEM 12(3), 2011, on
Pinocchio models of any URDF.
"""

from hybridnn.control.hybrid import HybridController, HybridOutput
from hybridnn.control.impedance import ImpedanceController
from hybridnn.control.interface import Controller, ControlOutput, Measurement
from hybridnn.control.network import Network
from hybridnn.control.raibert_craig import RaibertCraigController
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
from hybridnn.model.arms import (
    perturb_urdf,
    perturbed,
    planar_chain,
    three_link_planar,
    two_link_planar,
)
from hybridnn.model.closed_form import TwoLinkClosedForm
from hybridnn.model.friction import Friction
from hybridnn.model.ik import UnreachableStartError
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import PlaneSurface
from hybridnn.model.terms import RobotTerms
from hybridnn.scenarios.build import load_scenario, run_scenario
from hybridnn.simulation.faults import Faults
from hybridnn.simulation.loop import SafetyLimits, simulate
from hybridnn.simulation.plant import Contact, PinocchioPlant, Plant
from hybridnn.simulation.recorder import Recorder
from hybridnn.simulation.trajectory import Trajectory

__version__ = "0.4.0"

__all__ = [
    "ConfigurationError",
    "Contact",
    "ControlOutput",
    "Controller",
    "Faults",
    "Friction",
    "HybridController",
    "HybridNNError",
    "HybridOutput",
    "ImpedanceController",
    "InvalidFrameError",
    "InvalidJointError",
    "Measurement",
    "Network",
    "PinocchioPlant",
    "PlaneSurface",
    "Plant",
    "RaibertCraigController",
    "Recorder",
    "RobotLoadError",
    "RobotModel",
    "RobotTerms",
    "SafetyLimits",
    "ScenarioError",
    "ShapeError",
    "Trajectory",
    "TwoLinkClosedForm",
    "UnknownRobotError",
    "UnreachableStartError",
    "load_scenario",
    "perturb_urdf",
    "perturbed",
    "planar_chain",
    "run_scenario",
    "simulate",
    "three_link_planar",
    "two_link_planar",
]
