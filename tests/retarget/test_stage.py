"""The retarget stage: key poses -> key configurations (IK, then moved out of collision)."""

from __future__ import annotations

import torch

from geodesic_transfer.collision.providers import SelfCollisionProvider
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.motion import load_motion
from geodesic_transfer.resources import SYNTHETIC_CLIP
from geodesic_transfer.retarget import map_key_poses, retarget_key_poses, solve_key_configurations
from geodesic_transfer.robot import load_robot

SYNTHETIC = SYNTHETIC_CLIP


def test_the_stage_is_ik_then_clearance():
    arm = load_robot("armar6", "right")
    motion = load_motion(SYNTHETIC)
    key_poses = map_key_poses(motion, "right", arm, (0, motion.num_frames // 2, motion.num_frames - 1))
    alone = retarget_key_poses(arm, key_poses)  # no regions: the IK solutions as they are
    ik = solve_key_configurations(arm, key_poses)
    assert torch.equal(alone.q, ik.q) and torch.equal(alone.ik.q, ik.q)
    hands = arm.link_pose(alone.q)[:, :3, 3]
    assert torch.allclose(alone.hand_errors, (hands - key_poses.positions_robot).norm(dim=-1))
    provider = SelfCollisionProvider(arm, load_collision_model())
    cleared = retarget_key_poses(arm, key_poses, providers=(provider, None))
    assert cleared.q.shape == (3, arm.dof)
    assert bool((provider.signed_distances(cleared.q).min(-1).values > 0).all())  # clear of self-collision
