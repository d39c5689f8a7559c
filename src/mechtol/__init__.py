"""mechtol: robust design and tolerance synthesis of mechanisms and robot manipulators."""

from .accuracy import Accuracy
from .chains import Chain, DHRow, Origin
from .closedloop import LoopMechanism, Singularities
from .comparison import MethodResult, compare_methods
from .corners import candidate_corners
from .dimensioning import DesignGrid, RobustDesign, evaluate_grid, robust_dimensions
from .errors import InputError, MechtolError, SingularPoseWarning, UnreachableTargetError
from .inverse import InverseSolutions, inverse_kinematics
from .jacobians import JacobianCheck, numerical_jacobian
from .kernels import robustness_indices, stacked_robustness_indices
from .model import FunctionMechanism, Mechanism, Output, Poses, Variable
from .multiobjective import EpsilonDesign, ParetoFront, epsilon_constraint, pareto_front
from .robots import robot
from .sensitivity import (
    Sensitivity,
    SensitivityEllipsoid,
    check_jacobian,
    sensitivity,
    sensitivity_jacobian,
)
from .serial import ChainMechanism, MDHRow, SerialChain
from .synthesis import (
    METHODS,
    CostModel,
    InfeasibleToleranceError,
    Influence,
    ToleranceBox,
    synthesize_tolerances,
)
from .urdf import read_urdf
from .validation import (
    BoxValidation,
    MonteCarlo,
    WorstCase,
    monte_carlo,
    validate_box,
    worst_case,
)

__version__ = "0.1.0"

__all__ = [
    "METHODS",
    "Accuracy",
    "BoxValidation",
    "Chain",
    "ChainMechanism",
    "CostModel",
    "DHRow",
    "DesignGrid",
    "EpsilonDesign",
    "FunctionMechanism",
    "InfeasibleToleranceError",
    "Influence",
    "InputError",
    "InverseSolutions",
    "JacobianCheck",
    "LoopMechanism",
    "MDHRow",
    "Mechanism",
    "MechtolError",
    "MethodResult",
    "MonteCarlo",
    "Origin",
    "Output",
    "ParetoFront",
    "Poses",
    "RobustDesign",
    "Sensitivity",
    "SensitivityEllipsoid",
    "SerialChain",
    "SingularPoseWarning",
    "Singularities",
    "ToleranceBox",
    "UnreachableTargetError",
    "Variable",
    "WorstCase",
    "__version__",
    "candidate_corners",
    "check_jacobian",
    "compare_methods",
    "epsilon_constraint",
    "evaluate_grid",
    "inverse_kinematics",
    "monte_carlo",
    "numerical_jacobian",
    "pareto_front",
    "read_urdf",
    "robot",
    "robust_dimensions",
    "robustness_indices",
    "sensitivity",
    "sensitivity_jacobian",
    "stacked_robustness_indices",
    "synthesize_tolerances",
    "validate_box",
    "worst_case",
]
