"""The key configurations of a scene: a start and a goal, or the key poses of a motion.

A motion goes through the stages once, here: load the recording (frames [start_frame,
end_frame)) -> the subject's human arm model -> segmentation into human-metric geodesics ->
the boundary hand poses mapped to the robot arm of the config -> the retarget stage (IK, moved
out of collision; :mod:`geodesic_transfer.retarget.stage`). The scaled human hand path at
every frame is the reference of ``hand_path_deviation_m``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from geodesic_transfer.collision.obstacles import base_from_world
from geodesic_transfer.config.experiment import ExperimentConfig
from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.human.mmm_arm import mmm_arm
from geodesic_transfer.motion import Motion, load_motion
from geodesic_transfer.retarget import IKSettings, KeyPoses, RetargetedKeys, retarget_key_poses
from geodesic_transfer.retarget.ik import neutral_configuration, solve_ik
from geodesic_transfer.retarget.keyposes import check_robot_side, check_side, map_key_poses
from geodesic_transfer.robot.frames import transform_points
from geodesic_transfer.scene import KeyConfigurations
from geodesic_transfer.segmentation import Segmentation, segment_motion

RATE_SINGLE = 100.0  # Hz, sampling of single-geodesic scenes


def single_scene_keys(arm, config: ExperimentConfig) -> KeyConfigurations:
    """The start and goal of a single-geodesic scene: each its joints, or its world-frame hand
    position solved by IK (the start from the neutral pose, the goal from the start)."""
    T_base_world = base_from_world(arm)
    qs, hands = [], []
    q_prev = neutral_configuration(arm)  # the first hand target is solved from the neutral pose
    for name in ("start", "goal"):
        end = getattr(config.scene, name)
        if end.joints is not None:
            if len(end.joints) != arm.dof:
                raise ConfigFileError(
                    f"scene.{name}.joints: {len(end.joints)} values given; {arm.name} has "
                    f"{arm.dof} joints ({', '.join(arm.joint_names)})."
                )
            q = torch.tensor(end.joints, dtype=torch.float64)
            hands.append(arm.link_pose(q)[:3, 3])
        else:
            target = transform_points(T_base_world, torch.tensor(end.hand, dtype=torch.float64))
            solution = solve_ik(arm, target, q_prev)
            if not solution.reachable:
                raise ConfigFileError(
                    f"scene.{name}.hand: {end.hand} is out of reach of {arm.name}: the nearest "
                    f"reachable hand position is {1e3 * solution.residual_m:.0f} mm away; move the "
                    "target or give joints instead."
                )
            q = solution.q
            hands.append(target)
        qs.append(q)
        q_prev = q
    times = torch.tensor([0.0, config.scene.duration], dtype=torch.float64)
    return KeyConfigurations(torch.stack(qs), times, torch.stack(hands), RATE_SINGLE)


def check_end_points(arm, keys: KeyConfigurations, self_provider, obstacle_provider) -> None:
    """Refuse a start or goal beyond a joint limit, in self-collision or inside an obstacle."""
    with torch.no_grad():
        for i, field_name in enumerate(("scene.start", "scene.goal")):
            q = keys.q[i : i + 1]
            margin = torch.minimum(q - arm.lower, arm.upper - q)[0]
            if bool((margin < 0).any()):  # a limit itself is within (inclusive bounds)
                j = int(torch.argmin(margin))
                raise ConfigFileError(
                    f"{field_name}: joint '{arm.joint_names[j]}' = {float(q[0, j]):.4g} is outside "
                    f"its limits [{float(arm.lower[j]):.4g}, {float(arm.upper[j]):.4g}]."
                )
            for kind, provider in (("self-collision", self_provider), ("an obstacle", obstacle_provider)):
                if provider is None or not provider.num_regions:
                    continue
                d = provider.distances(q).distance[0]
                if bool((d <= 0).any()):
                    r = int(torch.argmin(d))
                    names = getattr(provider, "region_names", None)
                    what = f" ({names[r]})" if names else ""
                    raise ConfigFileError(
                        f"{field_name}: the configuration is in {kind}{what}, distance "
                        f"{float(d[r]):.4g} m; move it or the obstacle (scene.obstacles)."
                    )


@dataclass(frozen=True)
class MotionRetargeting:
    """What the stages made of a motion: its segmentation, the key poses (the boundary hand
    poses mapped to the robot), the key configurations and the human arm model."""

    segmentation: Segmentation
    key_poses: KeyPoses
    keys: RetargetedKeys
    human_arm: object


def retarget_motion(
    motion: Motion,
    side: str,
    robot_arm,
    *,
    tolerance: float,
    distance: str = "joint",
    method: str = "riemannian",
    providers=(),
    orientation: bool = False,
    segmentation_options: dict | None = None,
    mapping_options: dict | None = None,
    ik_settings: IKSettings | None = None,
    q_neutral: torch.Tensor | None = None,
    boundaries: list[int] | None = None,
    segmentation: Segmentation | None = None,
) -> MotionRetargeting:
    """Segment the ``side`` ('right' | 'left') arm of ``motion`` into geodesics under the
    subject's human metric, map the boundary hand poses to ``robot_arm`` (the robot arm of
    the same side) and retarget them (:func:`~geodesic_transfer.retarget.retarget_key_poses`:
    IK, then moved out of the regions of ``providers``).

    ``tolerance``, ``distance``, ``method`` and ``segmentation_options`` (min/max segment
    frames, ...) go to the segmentation; ``mapping_options`` (``robot_shoulder_link`` /
    ``robot_arm_length``) to :func:`~geodesic_transfer.retarget.map_key_poses`; ``orientation``,
    ``ik_settings`` and ``q_neutral`` to the IK. ``boundaries`` (frame indices, first and last
    frame included) replace the segmentation's as the key frames (both arms of a two-arm
    transfer at the union of their boundaries); ``segmentation``: that arm's segmentation of
    ``motion`` when it is already at hand (not computed again)."""
    check_side(side)
    check_robot_side(robot_arm, side)
    human_arm = mmm_arm(side, motion.subject_height, motion.subject_mass)
    if segmentation is None:
        segmentation = segment_motion(
            motion,
            side,
            tolerance=tolerance,
            method=method,
            distance=distance,
            human_arm=human_arm,
            **(segmentation_options or {}),
        )
    key_frames = segmentation.boundaries if boundaries is None else boundaries
    key_poses = map_key_poses(motion, side, robot_arm, key_frames, human_arm=human_arm, **(mapping_options or {}))
    keys = retarget_key_poses(
        robot_arm,
        key_poses,
        providers=providers,
        orientation=orientation,
        ik_settings=ik_settings,
        q_neutral=q_neutral,
    )
    return MotionRetargeting(segmentation, key_poses, keys, human_arm)


def scene_motion(config: ExperimentConfig, motion_path: Path) -> Motion:
    """The motion of ``config.scene.motion`` read from ``motion_path``, cut to its frames
    [start_frame, end_frame); frames beyond the recording are bad input."""
    mc = config.scene.motion
    assert mc is not None, "a scene without a motion has no motion frames"
    motion = load_motion(motion_path, repair_nan=mc.repair_nan)
    end = mc.end_frame if mc.end_frame is not None else motion.num_frames
    if mc.start_frame >= motion.num_frames:
        raise ConfigFileError(
            f"scene.motion.start_frame: {mc.start_frame} is beyond the motion's {motion.num_frames} "
            f"frames; choose 0 <= start_frame < {motion.num_frames}."
        )
    if end > motion.num_frames:
        raise ConfigFileError(
            f"scene.motion.end_frame: {end} is beyond the motion's {motion.num_frames} frames; "
            f"choose end_frame <= {motion.num_frames} or leave it out (the motion's end)."
        )
    return motion.slice_frames(mc.start_frame, end)


def motion_segmentation(config: ExperimentConfig, motion: Motion) -> Segmentation:
    """The segmentation of ``config``'s arm of ``motion`` (the motion cut to the scene's
    frames), as :func:`motion_keys` makes it."""
    mc = config.scene.motion
    assert mc is not None, "a scene without a motion has no segments"
    human_arm = mmm_arm(mc.arm, motion.subject_height, motion.subject_mass)
    return segment_motion(
        motion, mc.arm, tolerance=mc.tolerance, method=mc.method, distance=mc.distance, human_arm=human_arm
    )


def motion_keys(
    arm,
    config: ExperimentConfig,
    motion_path: Path,
    providers=(),
    boundaries: list[int] | None = None,
    segmentation: Segmentation | None = None,
) -> KeyConfigurations:
    """The key configurations of ``config``'s motion (read from ``motion_path``) on ``arm``,
    moved out of the regions of ``providers``, with the scaled human hand path at every frame;
    ``boundaries`` (frames of the cut motion): key frames instead of the segmentation's;
    ``segmentation``: the arm's segmentation when already made (:func:`motion_segmentation`)."""
    mc = config.scene.motion
    assert mc is not None, "a scene without a motion has no motion keys"
    motion = scene_motion(config, motion_path)
    rc = config.retarget
    settings = IKSettings(
        orientation_weight=rc.orientation_weight,
        joint_margin=rc.joint_margin,
        nearness_regularization=rc.nearness_regularization,
    )
    result = retarget_motion(
        motion,
        mc.arm,
        arm,
        tolerance=mc.tolerance,
        distance=mc.distance,
        method=mc.method,
        providers=providers,
        orientation=rc.orientation,
        ik_settings=settings,
        boundaries=boundaries,
        segmentation=segmentation,
    )
    every_frame = map_key_poses(motion, mc.arm, arm, list(range(motion.num_frames)), human_arm=result.human_arm)
    reference = torch.as_tensor(every_frame.positions_robot, dtype=torch.float64).clone()
    reference_times = every_frame.times - every_frame.times[0]
    times = torch.as_tensor(result.keys.ik.times, dtype=torch.float64)
    times = times - times[0]
    targets = torch.as_tensor(result.key_poses.positions_robot, dtype=torch.float64)
    return KeyConfigurations(
        result.keys.q,
        times,
        targets,
        float(motion.frame_rate),
        hand_reference=reference,
        reference_times=reference_times,
        info={
            "motion": motion,
            "segmentation": result.segmentation,
            "keyposes": result.key_poses,
            "robot_keys": result.keys.ik,
        },
    )
