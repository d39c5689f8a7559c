"""mechtol: robust design and tolerance synthesis of mechanisms and robot manipulators."""

from .dimensioning import DesignGrid, RobustDesign, evaluate_grid, robust_dimensions
from .errors import InputError, MechtolError, SingularPoseWarning, UnreachableTargetError
from .jacobians import JacobianCheck, numerical_jacobian
from .kernels import robustness_indices, stacked_robustness_indices
from .model import FunctionMechanism, Mechanism, Output, Poses, Variable
from .sensitivity import (
    Sensitivity,
    SensitivityEllipsoid,
    check_jacobian,
    sensitivity,
    sensitivity_jacobian,
)
from .serial import ChainMechanism, MDHRow, SerialChain

__version__ = "0.1.0"

__all__ = [
    "ChainMechanism",
    "DesignGrid",
    "FunctionMechanism",
    "InputError",
    "JacobianCheck",
    "MDHRow",
    "Mechanism",
    "MechtolError",
    "Output",
    "Poses",
    "RobustDesign",
    "Sensitivity",
    "SensitivityEllipsoid",
    "SerialChain",
    "SingularPoseWarning",
    "UnreachableTargetError",
    "Variable",
    "__version__",
    "check_jacobian",
    "evaluate_grid",
    "numerical_jacobian",
    "robust_dimensions",
    "robustness_indices",
    "sensitivity",
    "sensitivity_jacobian",
    "stacked_robustness_indices",
]
