"""Retargeting to the Unitree G1: the arm-length scaling anchors at the entry's shoulder link
(the shoulder roll link, 0.41 m from the hand), the MMM axes map onto the G1's (x forward, y left,
z up), and key-pose IK on its 7-DoF arms reaches the key poses, left and right."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import torch

from geodesic_transfer.human import mmm_arm
from geodesic_transfer.motion import load_motion
from geodesic_transfer.pipeline.keys import retarget_motion
from geodesic_transfer.resources import SYNTHETIC_CLIP
from geodesic_transfer.retarget import IKSettings, map_key_poses, robot_body_axes
from geodesic_transfer.robot import load_robot

MOTIONS = {"right": "take_book_from_shelf_right_arm_01", "left": "wave_left01"}


@pytest.fixture(scope="module")
def robots():
    return {side: load_robot("g1", side) for side in ("right", "left")}


def test_mmm_axes_on_the_g1(robots):
    # MMM x (right) -> G1 -y, y (forward) -> +x, z (up) -> +z
    expected = torch.tensor([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], dtype=torch.float64)
    for arm in robots.values():
        assert torch.equal(robot_body_axes(arm), expected)


@pytest.mark.parametrize("side", ["right", "left"])
def test_scaling_anchors_at_the_shoulder_roll_link(robots, side):
    arm = robots[side]
    motion = load_motion(SYNTHETIC_CLIP)
    human = mmm_arm(side, motion.subject_height, motion.subject_mass)
    kp = map_key_poses(motion, side, arm, [0, motion.num_frames - 1])
    assert kp.robot_shoulder_link == f"{side}_shoulder_roll_link"
    assert kp.robot_arm_length == pytest.approx(0.41156, abs=1e-4)
    assert kp.scale == pytest.approx(kp.robot_arm_length / float(human.arm_length()))
    shoulder = arm.link_pose(torch.zeros(1, arm.dof, dtype=torch.float64), kp.robot_shoulder_link)[0, :3, 3]
    assert torch.allclose(kp.robot_shoulder, shoulder)
    # every target lies within the scaled reach of the shoulder
    reach = (kp.positions_robot - shoulder).norm(dim=1)
    assert bool((reach <= kp.robot_arm_length + 1e-9).all())


@pytest.mark.realdata
@pytest.mark.parametrize("side", ["right", "left"])
def test_key_pose_ik_on_the_g1_arms(shared_data, robots, side):
    arm = robots[side]
    motion = load_motion(shared_data / "kit" / f"{MOTIONS[side]}.xml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        retargeted = retarget_motion(motion, side, arm, tolerance=0.15)
    ik = retargeted.keys.ik
    q = ik.q
    margin = IKSettings().joint_margin
    assert bool(((q >= arm.lower + margin - 1e-9) & (q <= arm.upper - margin + 1e-9)).all())
    residual = ik.residuals_m.numpy()
    reachable = ik.reachable.numpy()
    print(
        f"g1/{side} {MOTIONS[side]}: {reachable.sum()}/{len(reachable)} reachable, "
        f"residuals mm {np.round(residual * 1e3, 2)}"
    )
    assert reachable.mean() >= 0.8
    assert residual[reachable].max() < IKSettings().reach_tolerance
