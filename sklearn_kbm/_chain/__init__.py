"""The factored-chain wing: a serial arm kept as a product of joint factors.

``newton_euler`` (the joint factors and their Newton-Euler recursion, complex
step capable), ``fit`` (variable projection and the multistart), ``physical``
(physically consistent inertial parameters), ``components`` (M, gravity,
Coriolis, friction, energies), ``estimator`` (:class:`KBMChainDynamics`),
``evaluator`` (control-rate evaluators) and ``export`` (URDF, Pinocchio and
MuJoCo models; those libraries are imported there only).
"""

from .newton_euler import chain_torques, geometry_size, gravity_vector, split_geometry

__all__ = ["chain_torques", "geometry_size", "gravity_vector", "split_geometry"]
