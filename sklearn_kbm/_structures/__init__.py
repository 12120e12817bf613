"""One object per model structure: what differs between the KBM models.

A KBM model is a linear system ``Phi(X) W = T`` whose rows, column layout and
coefficient shapes depend on its structure:

* :class:`KinematicsStructure` (:mod:`.base`) - forward kinematics, ``G B(q) = x``: one row
  per sample, one column of ``W`` per output;
* :class:`PaperStructure` (:mod:`.paper`) - the paper's inverse dynamics, each torque its own
  linear model of ``B_(M,C,h)``: one row per sample, one column per joint;
* :class:`LagrangianStructure` (:mod:`.lagrangian`) - one symmetric ``M(q)`` and one potential
  ``V(q)`` shared by every torque: ``n`` rows per sample (weighted per joint),
  one shared column.

The estimators choose the object once (from ``structure``) and delegate to it;
the fit, the estimation modes and the evaluators read the structure's rows and
column layout, never the structure's name. The objects are built on demand
from the fitted attributes (cheap: they hold references), so that a model
file carries only the estimator's own attributes.
"""

from __future__ import annotations

from .base import PREDICT_CHUNK_BYTES, KinematicsStructure, in_chunks
from .lagrangian import LagrangianStructure
from .paper import PaperStructure

__all__ = [
    "DYNAMICS_STRUCTURES",
    "PREDICT_CHUNK_BYTES",
    "KinematicsStructure",
    "LagrangianStructure",
    "PaperStructure",
    "in_chunks",
]

#: ``KBMInverseDynamics(structure=...)`` -> its structure class
DYNAMICS_STRUCTURES = {"paper": PaperStructure, "lagrangian": LagrangianStructure}
