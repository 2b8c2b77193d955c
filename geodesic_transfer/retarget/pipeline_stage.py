"""The retargeting stage: motion -> segmentation -> key poses -> robot key configurations."""

from __future__ import annotations

from geodesic_transfer.errors import RetargetingError
from geodesic_transfer.retarget.ik import IKSettings, solve_key_configurations
from geodesic_transfer.retarget.keyposes import check_robot_side, check_side, map_key_poses

__all__ = ["SIDES", "retarget_motion"]

SIDES = ("right", "left", "both")


def _retarget_one(
    motion,
    side,
    robot_arm,
    *,
    tolerance,
    distance,
    method,
    orientation,
    segmentation_options,
    mapping_options,
    ik_settings,
    q_neutral,
):
    from geodesic_transfer.human.mmm_arm import mmm_arm
    from geodesic_transfer.robot.registry import load_robot
    from geodesic_transfer.segmentation import segment_motion

    robot_arm = robot_arm if robot_arm is not None else load_robot("armar6", side)
    check_robot_side(robot_arm, side)
    human_arm = mmm_arm(side, motion.subject_height, motion.subject_mass)
    segmentation = segment_motion(
        motion,
        side,
        tolerance=tolerance,
        method=method,
        distance=distance,
        human_arm=human_arm,
        **(segmentation_options or {}),
    )
    key_poses = map_key_poses(
        motion, side, robot_arm, segmentation.boundaries, human_arm=human_arm, **(mapping_options or {})
    )
    configurations = solve_key_configurations(
        robot_arm, key_poses, orientation=orientation, q_neutral=q_neutral, settings=ik_settings
    )
    return segmentation, key_poses, configurations


def retarget_motion(
    motion,
    side: str,
    robot_arm=None,
    *,
    tolerance: float,
    distance: str = "joint",
    method: str = "riemannian",
    orientation: bool = False,
    segmentation_options: dict | None = None,
    mapping_options: dict | None = None,
    ik_settings: IKSettings | None = None,
    q_neutral=None,
):
    """Segment the ``side`` arm of ``motion`` into geodesics, map the boundary hand poses to the
    robot and solve their IK.

    Args:
        motion: a :class:`~geodesic_transfer.motion.Motion` (KIT/MMM).
        side: 'right', 'left' (the human arm; it goes to the robot arm of the same side) or
            'both' (each arm on its own; returns a dict side -> triple).
        robot_arm: the robot arm (default ``load_robot('armar6', side)``); for 'both' a mapping
            {'right': arm, 'left': arm} or None.
        tolerance, distance, method: segmentation (see :mod:`geodesic_transfer.segmentation`).
        orientation: also match the hand orientation (weight ``ik_settings.orientation_weight``).
        segmentation_options: extra keywords of the segmenter (min/max segment frames, ...).
        mapping_options: ``robot_shoulder_link`` / ``robot_arm_length`` of :func:`map_key_poses`.

    Returns:
        (Segmentation, KeyPoses, RobotKeyConfigurations), or for 'both' a dict of them.
    """
    check_side(side, SIDES)
    options = dict(
        tolerance=tolerance,
        distance=distance,
        method=method,
        orientation=orientation,
        segmentation_options=segmentation_options,
        mapping_options=mapping_options,
        ik_settings=ik_settings,
        q_neutral=q_neutral,
    )
    if side != "both":
        if isinstance(robot_arm, dict):
            robot_arm = robot_arm.get(side)
        return _retarget_one(motion, side, robot_arm, **options)
    arms = robot_arm or {}
    if not isinstance(arms, dict):
        raise RetargetingError("side='both' needs robot_arm={'right': arm, 'left': arm} (or None for ARMAR-6).")
    if q_neutral is not None:
        raise RetargetingError("side='both' takes no q_neutral; retarget each arm on its own.")
    return {s: _retarget_one(motion, s, arms.get(s), **options) for s in ("right", "left")}
