"""Baselines for comparison: LWPR, a tuned GPR, and the rigid-body oracle."""

from ._ard_gpr import ARDGaussianProcessRegressor
from ._gpr import PerOutputRegressor, make_gpr
from ._lwpr import LWPRRegressor
from ._rigid_body import RigidBodyRegressor

__all__ = [
    "ARDGaussianProcessRegressor",
    "LWPRRegressor",
    "PerOutputRegressor",
    "RigidBodyRegressor",
    "make_gpr",
]
