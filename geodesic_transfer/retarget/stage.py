"""The retargeting stage: human key poses -> robot key configurations.

Its inputs are the key poses (the human hand poses at the segment boundaries, mapped into the
robot's base frame by :func:`~geodesic_transfer.retarget.keyposes.map_key_poses`), the robot
arm, the IK settings and the distance providers of the scene's regions; it returns the key
joint configurations: the IK solution of every key pose (:func:`solve_key_configurations`),
moved out of self-collision and obstacles where IK left them in
(:func:`clear_key_configurations`). Where the key poses come from (the motion, its
segmentation, the human model) is the pipeline's business (``pipeline/keys.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from geodesic_transfer.retarget.clearance import clear_key_configurations
from geodesic_transfer.retarget.ik import IKSettings, RobotKeyConfigurations, solve_key_configurations
from geodesic_transfer.retarget.keyposes import KeyPoses


@dataclass(frozen=True)
class RetargetedKeys:
    """The key configurations of a motion: ``ik`` the IK solution of every key pose, ``q``
    (G+1, d) those configurations moved out of collision, ``hand_errors`` (G+1,) m the hand's
    distance from its target in ``q``."""

    ik: RobotKeyConfigurations
    q: torch.Tensor
    hand_errors: torch.Tensor


def retarget_key_poses(
    robot_arm,
    key_poses: KeyPoses,
    *,
    providers=(),
    orientation: bool = False,
    ik_settings: IKSettings | None = None,
    q_neutral: torch.Tensor | None = None,
) -> RetargetedKeys:
    """The key configurations of ``key_poses`` on ``robot_arm``: IK of every pose in order
    (warm-started, the first from ``q_neutral``; ``orientation`` also matches the hand's
    orientation), then each configuration closer than 1 cm to a region of ``providers`` (the
    scene's distance providers; None entries are skipped) moved out of it, keeping the hand
    target. Out-of-reach poses and moved keys that miss their target warn
    (:class:`~geodesic_transfer.retarget.ik.ReachabilityWarning`)."""
    ik = solve_key_configurations(
        robot_arm, key_poses, orientation=orientation, q_neutral=q_neutral, settings=ik_settings
    )
    targets = torch.as_tensor(key_poses.positions_robot, dtype=torch.float64)
    q, errors = clear_key_configurations(robot_arm, torch.as_tensor(ik.q, dtype=torch.float64), targets, providers)
    return RetargetedKeys(ik, q, errors)


__all__ = ["RetargetedKeys", "retarget_key_poses"]
