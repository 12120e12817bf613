"""Baselines for comparison: LWPR, a tuned GPR, and the rigid-body oracle."""

from ._gpr import PerOutputRegressor, make_gpr
from ._lwpr import LWPRRegressor
from ._rigid_body import RigidBodyRegressor

__all__ = ["LWPRRegressor", "PerOutputRegressor", "RigidBodyRegressor", "make_gpr"]
