"""sklearn_kbm: Kinematic Bézier Maps for robot kinematics and dynamics.

Estimators with the scikit-learn API that learn the forward kinematics and the
inverse dynamics of serial revolute robots exactly, from the structure of the
problem (rational Bézier / Fourier tensor-product bases).
"""

from . import _legacy  # noqa: F401  (the module paths of 0.1.0, for model files)
from ._chain.estimator import KBMChainDynamics
from ._detect import ResidualChangeDetector
from ._dynamics import KBMInverseDynamics
from ._features import BezierFeatures, InverseDynamicsFeatures
from ._inertia import InertiaCertificate
from ._kinematics import KBMForwardKinematics
from ._semiparametric import SemiParametricRegressor
from .evaluators import (
    ChainTorqueEvaluator,
    LagrangianTorqueEvaluator,
    PositionEvaluator,
    RLSTorqueEvaluator,
    TorqueEvaluator,
)

__version__ = "0.1.0"

__all__ = [
    "BezierFeatures",
    "ChainTorqueEvaluator",
    "InertiaCertificate",
    "InverseDynamicsFeatures",
    "KBMChainDynamics",
    "KBMForwardKinematics",
    "KBMInverseDynamics",
    "LagrangianTorqueEvaluator",
    "PositionEvaluator",
    "RLSTorqueEvaluator",
    "ResidualChangeDetector",
    "SemiParametricRegressor",
    "TorqueEvaluator",
    "__version__",
]
