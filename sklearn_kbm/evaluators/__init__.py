"""Control-rate evaluators of fitted models: one sample in microseconds.

``predict`` validates its input and builds the whole design; a controller
calls the model once per step with one sample, where that overhead is most of
the cost. An evaluator is built once from a fitted model (``Evaluator(model)``,
or the model's ``fast_predictor()`` / ``adaptive_predictor()``) and then does
only arithmetic, in the frequency basis ``cos(k . q)``, ``sin(k . q)`` to which
every fitted basis is mapped exactly. Evaluators do no input validation, are
snapshots of the model (later fits do not change them), and are not
thread-safe (one per thread); they pickle and deep-copy.

* :class:`TorqueEvaluator` - inverse dynamics in the paper's structure
  ``B_(M,C,h)`` (either structure; adapts by NLMS);
* :class:`LagrangianTorqueEvaluator` - inverse dynamics from the Lagrangian
  parameters (``M``, its gradient and ``dV/dq``), cheaper from 5 joints;
* :class:`RLSTorqueEvaluator` - a :class:`TorqueEvaluator` that adapts the
  Lagrangian parameters by recursive least squares;
* :class:`PositionEvaluator` - forward kinematics and its Jacobian;
* :class:`ChainTorqueEvaluator` - the factored chain
  (:class:`~sklearn_kbm.KBMChainDynamics`) by Newton-Euler on floats;
* :class:`ChainRNEAEvaluator` - the factored chain through Pinocchio's RNEA
  on its exported model;
* :class:`ChainRLSEvaluator` - the factored chain adapted by recursive least
  squares, one sample per step.
"""

from .._chain.adaptive import ChainRLSEvaluator
from .._chain.evaluator import ChainRNEAEvaluator, ChainTorqueEvaluator
from ._lagrangian import LagrangianTorqueEvaluator
from ._position import PositionEvaluator
from ._rls import RLSTorqueEvaluator
from ._torque import TorqueEvaluator

__all__ = [
    "ChainRLSEvaluator",
    "ChainRNEAEvaluator",
    "ChainTorqueEvaluator",
    "LagrangianTorqueEvaluator",
    "PositionEvaluator",
    "RLSTorqueEvaluator",
    "TorqueEvaluator",
]
