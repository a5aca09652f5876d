"""hybridnn: neural-network hybrid force/position control for any arm.

The controller of Kumar, Panwar, Sukavanam, Sharma and Borm, "Neural Network Based
Hybrid Force/Position Control for Robot Manipulators", IJPEM 12(3), 2011, on
Pinocchio models of any URDF.
"""

from hybridnn.control.anchors.admittance import AdmittanceController
from hybridnn.control.anchors.franka_force import FrankaForceController
from hybridnn.control.anchors.fzi_compliance import CartesianComplianceController
from hybridnn.control.anchors.fzi_force import CartesianForceController
from hybridnn.control.anchors.osc import OperationalSpaceController
from hybridnn.control.envelope import Envelope
from hybridnn.control.feasibility import InfeasibleTaskError, TaskCheck, check_task
from hybridnn.control.hybrid import HybridController, HybridOutput
from hybridnn.control.impedance import ImpedanceController
from hybridnn.control.interface import Controller, ControlOutput, Measurement
from hybridnn.control.network import Network
from hybridnn.control.raibert_craig import RaibertCraigController
from hybridnn.control.settings import ControllerSettings
from hybridnn.control.timing import StepTimer, steady_loop
from hybridnn.control.wrist import WristCompensation
from hybridnn.exceptions import (
    ConfigurationError,
    HybridNNError,
    InvalidFrameError,
    InvalidJointError,
    PluginError,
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
from hybridnn.model.joints import JointTable
from hybridnn.model.robot import RobotModel
from hybridnn.model.surface import PlaneSurface
from hybridnn.model.terms import RobotTerms
from hybridnn.model.wrist import Tool, WristMount
from hybridnn.scenarios.build import load_scenario, run_scenario
from hybridnn.scenarios.registry import (
    ControllerContext,
    PlantContext,
    register_controller,
    register_plant,
    register_surface,
)
from hybridnn.scenarios.scenario import Scenario
from hybridnn.scenarios.task import ScenarioTask, scenario_task
from hybridnn.simulation.collisions import LinkClearance, WorkpieceCollisionError
from hybridnn.simulation.compiled_loop import CompiledRun, run_compiled
from hybridnn.simulation.faults import Faults
from hybridnn.simulation.loop import SafetyLimits, simulate
from hybridnn.simulation.plant import Contact, PinocchioPlant, Plant
from hybridnn.simulation.trajectory import Trajectory
from hybridnn.studies.recorder import Recorder

__version__ = "0.5.0"

__all__ = [
    "AdmittanceController",
    "CartesianComplianceController",
    "CartesianForceController",
    "CompiledRun",
    "ConfigurationError",
    "Contact",
    "ControlOutput",
    "Controller",
    "ControllerContext",
    "ControllerSettings",
    "Envelope",
    "Faults",
    "FrankaForceController",
    "Friction",
    "HybridController",
    "HybridNNError",
    "HybridOutput",
    "ImpedanceController",
    "InfeasibleTaskError",
    "InvalidFrameError",
    "InvalidJointError",
    "JointTable",
    "LinkClearance",
    "Measurement",
    "Network",
    "OperationalSpaceController",
    "PinocchioPlant",
    "PlaneSurface",
    "Plant",
    "PlantContext",
    "PluginError",
    "RaibertCraigController",
    "Recorder",
    "RobotLoadError",
    "RobotModel",
    "RobotTerms",
    "SafetyLimits",
    "Scenario",
    "ScenarioError",
    "ScenarioTask",
    "ShapeError",
    "StepTimer",
    "TaskCheck",
    "Tool",
    "Trajectory",
    "TwoLinkClosedForm",
    "UnknownRobotError",
    "UnreachableStartError",
    "WorkpieceCollisionError",
    "WristCompensation",
    "WristMount",
    "check_task",
    "load_scenario",
    "perturb_urdf",
    "perturbed",
    "planar_chain",
    "register_controller",
    "register_plant",
    "register_surface",
    "run_compiled",
    "run_scenario",
    "scenario_task",
    "simulate",
    "steady_loop",
    "three_link_planar",
    "two_link_planar",
]
