"""Baselines for comparison: LWPR, a tuned GPR, the rigid-body oracle and
Deep Lagrangian Networks (``DeLaNRegressor``, needs JAX)."""

from ._ard_gpr import ARDGaussianProcessRegressor
from ._delan import DeLaNRegressor
from ._gpr import PerOutputRegressor, make_gpr
from ._lwpr import LWPRRegressor
from ._rigid_body import RigidBodyRegressor

__all__ = [
    "ARDGaussianProcessRegressor",
    "DeLaNRegressor",
    "LWPRRegressor",
    "PerOutputRegressor",
    "RigidBodyRegressor",
    "make_gpr",
]
