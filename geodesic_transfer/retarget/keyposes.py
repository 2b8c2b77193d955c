"""Key poses: the human hand pose at the segment boundaries, mapped into the robot's base frame.

Human side. The hand pose is that of the MMM TCP (``'Hand R TCP'`` / ``'Hand L TCP'``) in the
arm's shoulder frame (``'RSsegment_link'`` / ``'LSsegment_link'``), from the recorded arm joints
alone: ``T_shoulder_tcp = FK(q_arm)``. Root motion and torso bending drop out, the axes are the
MMM thorax axes: **x = subject's right, y = forward, z = up** (see :mod:`geodesic_transfer.human`).

Robot side: the base frame of ARMAR-6 is ``torso``. The robot faces world +x with world z up, so
its forward, up and right directions in the world are (1, 0, 0), (0, 0, 1) and (0, -1, 0)
(right = forward x up). ``T_torso_world`` (the fixed ``'world'`` link seen from the torso) has the
rotation Rz(+pi/2), i.e. the torso is yawed by -pi/2 against the world, so in torso coordinates

    forward = R_torso_world (1, 0, 0) = (0, 1, 0) = torso +y
    up      = R_torso_world (0, 0, 1) = (0, 0, 1) = torso +z
    right   = R_torso_world (0,-1, 0) = (1, 0, 0) = torso +x

Hence the MMM axes map onto the ARMAR-6 torso axes by the identity: ``R_base_mmm = I``
(:func:`robot_body_axes` derives it from the model at run time rather than assuming it). The
geometry agrees: the right arm (``*_r1``) hangs off torso +x (its clavicle-like first joint
t12 at x = +0.09 m, the shoulder joint t23 at x = +0.38 m), the left (``*_r0``) off torso -x.

Mapping (paper Sec. VI-A: "the hand position is scaled proportionally to the total arm length"):

    x_robot = p_robot_shoulder + s R_base_mmm p_human,   s = L_robot / L_human,

with p_human the TCP in the human shoulder frame, L_human = ``human_arm.arm_length()`` (shoulder
joint centre to TCP, stretched), p_robot_shoulder the origin of the robot's shoulder link in the
base frame (default ``robot_arm.shoulder_link``, for ARMAR-6 ``arm_t23_*``, the shoulder joint
centre) and L_robot the stretched length from that link to the end link (1.04 m: s = 1.53 for a
1.83 m subject). ARMAR-6's ``arm_t12`` is a clavicle-like joint near the torso centre (0.30 m
inboard of t23/t34/t45); anchoring there (``robot_shoulder_link='arm_t12_r1'``) would count that
link in L_robot (1.34 m, s = 1.97) while the MMM arm has none (its clavicle joints are not
recorded), and a hanging human arm would map 1.24 m below t12, out of the robot's reach.

Orientation (optional): R_robot = R_base_mmm R_shoulder_tcp C, with C the fixed rotation taking
the robot hand frame to the MMM TCP frame's role. In both frames z points distally along the hand
(MMM TCP: rolled 180 deg from the wrist frame; ARMAR-6 ``hand_fixed``: 0.264 m along z of
``arm_t8``). The MMM wrist flexion axis (RWy, range [-1.57, 1.22]) is TCP y and the deviation
axis (RWx, [-0.52, 0.35]) TCP x; ARMAR-6's wider wrist joint t8 ([-1.52, 1.52]) turns about hand
y and t78 ([-0.64, 0.64]) about hand x. The palm lies on the side the TCP is offset to: MMM right
-x_tcp (x = -15 mm L), left +x_tcp; ARMAR-6 ``hand_fixed`` -x (x = -0.022 m from ``arm_t8``) on
both arms (r0 is r1 rotated, not mirrored). So C = I for the right arm and Rz(pi) for the left
(:func:`hand_alignment`). The C3D hand markers confirm it on the human side: the normal of the
plane of the wrist and hand markers (WTS, WPS, HTS, HPS; pointing to the palm) lies within 32 deg
of the MMM TCP's -x on every frame of the shipped recordings with markers (median 22 to 23 deg,
the markers' plane tilted about TCP y; every other TCP axis is at least 68 deg off), and the
hand's distal direction (wrist markers to hand markers) within 30 deg (median 21 to 23) of TCP z.

Left-arm motions go to the robot's left arm (``*_r0``), right-arm motions to ``*_r1``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from geodesic_transfer.collision.obstacles import base_from_world
from geodesic_transfer.errors import RetargetingError
from geodesic_transfer.human.mmm_arm import mmm_arm
from geodesic_transfer.robot.registry import ROBOTS

__all__ = [
    "ARM_SIDES",
    "HUMAN_PALM_AXIS",
    "ROBOT_PALM_AXIS",
    "KeyPoses",
    "hand_alignment",
    "human_hand_poses",
    "map_hand_poses",
    "map_key_poses",
    "robot_body_axes",
]

ARM_SIDES = ("right", "left")
#: The robot's forward and up directions in its ``world`` frame (ARMAR-6 faces +x, z up).
WORLD_FORWARD = (1.0, 0.0, 0.0)
WORLD_UP = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class KeyPoses:
    """Hand key poses of one arm at the segment boundaries (G + 1 poses for G segments).

    ``frames`` (G+1,) frame indices; ``times`` (G+1,) s since the motion's first frame;
    ``positions_robot`` (G+1, 3) m and ``orientations_robot`` (G+1, 3, 3) hand targets in the
    robot base frame; ``positions_human`` (G+1, 3) m and ``orientations_human`` (G+1, 3, 3) the
    human TCP in the human shoulder frame; ``scale`` = L_robot / L_human; ``R_base_mmm`` (3, 3)
    maps MMM shoulder-frame axes to robot base axes; ``robot_shoulder`` (3,) m anchor in the base
    frame; ``side`` the human arm; ``robot_arm`` the robot arm's name (e.g. 'armar6/left').
    """

    frames: tuple[int, ...]
    times: torch.Tensor
    positions_robot: torch.Tensor
    orientations_robot: torch.Tensor
    positions_human: torch.Tensor
    orientations_human: torch.Tensor
    scale: float
    R_base_mmm: torch.Tensor
    robot_shoulder: torch.Tensor
    side: str
    robot_arm: str
    robot_shoulder_link: str
    human_arm_length: float
    robot_arm_length: float

    @property
    def num_poses(self) -> int:
        return len(self.frames)


def check_side(side: str, allowed: Sequence[str] = ARM_SIDES) -> str:
    if side not in allowed:
        raise RetargetingError(f"unknown arm {side!r}; valid arms are: {', '.join(repr(s) for s in allowed)}.")
    return side


def check_robot_side(robot_arm, side: str) -> None:
    """A left human arm goes to the robot's left arm, a right one to the right arm."""
    if robot_arm.arm in ARM_SIDES and robot_arm.arm != side:
        raise RetargetingError(
            f"the {side} human arm must go to the robot's {side} arm, but {robot_arm.name} is its "
            f"{robot_arm.arm} arm; load it with load_robot('{robot_arm.robot}', '{side}')."
        )


def _zero(arm) -> torch.Tensor:
    return torch.clamp(torch.zeros(1, arm.dof, dtype=torch.float64), arm.lower, arm.upper)


def robot_body_axes(robot_arm, forward_world=WORLD_FORWARD, up_world=WORLD_UP) -> torch.Tensor:
    """R_base_mmm (3, 3): columns are the robot's right, forward and up directions in its base
    frame, i.e. the matrix taking MMM (x right, y forward, z up) coordinates to base coordinates.

    The world frame is the URDF root link's (:func:`base_from_world`; ARMAR-6: ``'world'``).
    """
    R_base_world = base_from_world(robot_arm)[:3, :3]
    forward = R_base_world @ torch.tensor(forward_world, dtype=torch.float64)
    up = R_base_world @ torch.tensor(up_world, dtype=torch.float64)
    right = torch.linalg.cross(forward, up)
    R = torch.stack([right, forward, up], dim=1)
    return torch.where(R.abs() < 1e-12, torch.zeros_like(R), R)


#: The palm normal (towards the palm) in the robot hand frame of ARMAR-6 (``hand_fixed`` -x,
#: both arms) and in the MMM TCP frame (right -x, left +x): module docstring.
ROBOT_PALM_AXIS = (-1.0, 0.0, 0.0)
HUMAN_PALM_AXIS = {"right": (-1.0, 0.0, 0.0), "left": (1.0, 0.0, 0.0)}


def hand_alignment(side: str, robot_arm) -> torch.Tensor:
    """C (3, 3) with R_robot_hand = R_base_mmm R_shoulder_tcp C (module docstring): the robot
    entry's ``hand_alignment`` of that arm (ARMAR-6: identity for the right arm, Rz(pi) for the
    left); identity where the entry gives none."""
    spec = ROBOTS.get(getattr(robot_arm, "robot", ""))
    arm = spec.arms.get(getattr(robot_arm, "arm", side)) if spec is not None else None
    if arm is None or arm.hand_alignment is None:
        return torch.eye(3, dtype=torch.float64)
    return torch.tensor(arm.hand_alignment, dtype=torch.float64)


def human_hand_poses(human_arm, motion, frames: Sequence[int] | None = None) -> torch.Tensor:
    """T_shoulder_tcp (F, 4, 4) of the human TCP in the human shoulder frame at ``frames``."""
    q = human_arm.arm_configuration(motion)
    if frames is not None:
        q = q[torch.as_tensor(list(frames), dtype=torch.long)]
    T_base_tcp = human_arm.link_pose(q, human_arm.end_link)
    if human_arm.base_link == human_arm.shoulder_link:
        return T_base_tcp
    T_base_shoulder = human_arm.link_pose(q, human_arm.shoulder_link)
    return torch.linalg.inv(T_base_shoulder) @ T_base_tcp


def map_key_poses(
    motion,
    side: str,
    robot_arm,
    frames: Sequence[int],
    *,
    human_arm=None,
    robot_shoulder_link: str | None = None,
    robot_arm_length: float | None = None,
) -> KeyPoses:
    """Hand poses of the ``side`` arm of ``motion`` at ``frames`` as robot hand targets.

    ``human_arm`` defaults to ``mmm_arm(side, height, mass)``; ``robot_shoulder_link`` (default
    ``robot_arm.shoulder_link``) anchors the mapping; ``robot_arm_length`` (m, default the
    stretched length from that link) sets the scale with the human arm length.
    """
    check_side(side)
    check_robot_side(robot_arm, side)
    frames = tuple(int(f) for f in frames)
    if not frames:
        raise RetargetingError("no key frames given; pass the segmentation boundaries.")
    bad = [f for f in frames if not 0 <= f < motion.num_frames]
    if bad:
        raise RetargetingError(f"key frame(s) {bad} are outside the motion's frames 0..{motion.num_frames - 1}.")
    human_arm = human_arm or mmm_arm(side, motion.subject_height, motion.subject_mass)
    if getattr(human_arm, "side", side) != side:
        raise RetargetingError(f"human_arm is the {human_arm.side} arm but side={side!r}.")
    T_h = human_hand_poses(human_arm, motion, frames)
    t = np.asarray(motion.timestamps)
    times = torch.tensor(t[list(frames)] - t[0], dtype=torch.float64)
    return map_hand_poses(
        T_h,
        side,
        robot_arm,
        float(human_arm.arm_length()),
        frames,
        times,
        robot_shoulder_link=robot_shoulder_link,
        robot_arm_length=robot_arm_length,
    )


def map_hand_poses(
    T_shoulder_tcp: torch.Tensor,
    side: str,
    robot_arm,
    human_arm_length: float,
    frames: Sequence[int],
    times: torch.Tensor,
    *,
    robot_shoulder_link: str | None = None,
    robot_arm_length: float | None = None,
) -> KeyPoses:
    """Map human TCP poses T_shoulder_tcp (F, 4, 4) (m, human shoulder frame) to robot hand
    targets in the robot base frame (module docstring); ``human_arm_length`` in m."""
    check_side(side)
    check_robot_side(robot_arm, side)
    link = robot_shoulder_link or robot_arm.shoulder_link
    try:
        robot_arm.link_index(link)
    except Exception as error:
        raise RetargetingError(f"robot_shoulder_link {link!r}: {error}") from error
    L_human = float(human_arm_length)
    L_robot = float(robot_arm_length) if robot_arm_length is not None else robot_arm.arm_length(link)
    for name, value in (("human arm length", L_human), ("robot_arm_length", L_robot)):
        if not (np.isfinite(value) and value > 0):
            raise RetargetingError(f"the {name} must be a positive length in m, got {value!r}.")
    scale = L_robot / L_human
    T_h = torch.as_tensor(T_shoulder_tcp, dtype=torch.float64).reshape(-1, 4, 4)
    R_bm = robot_body_axes(robot_arm)
    shoulder = robot_arm.link_pose(_zero(robot_arm), link)[0, :3, 3]
    positions = shoulder + scale * T_h[:, :3, 3] @ R_bm.T
    orientations = R_bm @ T_h[:, :3, :3] @ hand_alignment(side, robot_arm)
    return KeyPoses(
        frames=tuple(int(f) for f in frames),
        times=torch.as_tensor(times, dtype=torch.float64).reshape(-1).clone(),
        positions_robot=positions,
        orientations_robot=orientations,
        positions_human=T_h[:, :3, 3].clone(),
        orientations_human=T_h[:, :3, :3].clone(),
        scale=scale,
        R_base_mmm=R_bm,
        robot_shoulder=shoulder,
        side=side,
        robot_arm=robot_arm.name,
        robot_shoulder_link=link,
        human_arm_length=L_human,
        robot_arm_length=L_robot,
    )
