"""Executable trajectories: geodesic paths retimed within joint velocity, acceleration and
torque limits (TOPP-RA), and how far a timing is from those limits."""

from geodesic_transfer.timing.limits import DEFAULT_ACCELERATION, DynamicLimits, limits_for
from geodesic_transfer.timing.ratios import RATIO_NAMES, is_executable, limit_ratios
from geodesic_transfer.timing.retime import ExecutableTrajectory, retime_geodesics, retime_path, toppra_path

__all__ = [
    "DEFAULT_ACCELERATION",
    "RATIO_NAMES",
    "DynamicLimits",
    "ExecutableTrajectory",
    "is_executable",
    "limit_ratios",
    "limits_for",
    "retime_geodesics",
    "retime_path",
    "toppra_path",
]
