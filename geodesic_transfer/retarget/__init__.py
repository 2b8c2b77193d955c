"""Retargeting: human key poses (hand at the segment boundaries) -> robot key configurations.

:func:`map_key_poses` (:mod:`.keyposes`) maps the MMM hand poses, relative to the shoulder and
scaled by the ratio of arm lengths, into the robot's base frame (the frame conventions are worked
out in that module's docstring); :func:`solve_key_configurations` (:mod:`.ik`) solves their IK
within joint limits, warm-started and nearest in the kinetic-energy metric;
:func:`retarget_key_poses` (:mod:`.stage`) is the stage: key poses -> key configurations
(IK, then moved out of collision, :mod:`.clearance`). The pipeline composes it with the motion,
its segmentation and the human model (``pipeline/keys.py``).
"""

from geodesic_transfer.retarget.ik import (
    IKSettings,
    IKSolution,
    ReachabilityWarning,
    RobotKeyConfigurations,
    neutral_configuration,
    solve_ik,
    solve_key_configurations,
)
from geodesic_transfer.retarget.keyposes import (
    KeyPoses,
    hand_alignment,
    human_hand_poses,
    map_hand_poses,
    map_key_poses,
    robot_body_axes,
)
from geodesic_transfer.retarget.stage import RetargetedKeys, retarget_key_poses

__all__ = [
    "IKSettings",
    "IKSolution",
    "KeyPoses",
    "ReachabilityWarning",
    "RetargetedKeys",
    "RobotKeyConfigurations",
    "hand_alignment",
    "human_hand_poses",
    "map_hand_poses",
    "map_key_poses",
    "neutral_configuration",
    "retarget_key_poses",
    "robot_body_axes",
    "solve_ik",
    "solve_key_configurations",
]
