"""Robot data on Pinocchio: the PUMA 560, example-robot-data arms, samplers,
the paper's noise model, interpolation/extrapolation regions and the figure-eight;
and measured joint logs (``read_joint_log``, ``joint_side_log``, ``inverse_dynamics_from_log``).

Importing this module does not import Pinocchio; :func:`load_robot` does.
"""

from ._delays import estimate_velocity_delay
from ._derivatives import inverse_dynamics_from_log, noise_std
from ._joint_log import JointLog, read_joint_log
from ._load_robot import example_robot_data_dir, list_robots, load_robot
from ._robot import Robot
from ._samplers import (
    add_paper_noise,
    make_forward_kinematics,
    make_inverse_dynamics,
    paper_regions,
    sample_ranges,
)
from ._trajectory import figure_eight
from ._transmission import joint_side_log
from ._truth import lagrangian_parameters

__all__ = [
    "JointLog",
    "Robot",
    "add_paper_noise",
    "estimate_velocity_delay",
    "example_robot_data_dir",
    "figure_eight",
    "inverse_dynamics_from_log",
    "joint_side_log",
    "lagrangian_parameters",
    "list_robots",
    "load_robot",
    "make_forward_kinematics",
    "make_inverse_dynamics",
    "noise_std",
    "paper_regions",
    "read_joint_log",
    "sample_ranges",
]
