"""World and base frames of an arm: to_world / from_world are inverse, act on points and
poses alike, and agree with the obstacles' T_base_world."""

import pytest
import torch

from geodesic_transfer.collision.obstacles import base_from_world
from geodesic_transfer.errors import ConfigurationError
from geodesic_transfer.robot import load_robot


@pytest.fixture(scope="module")
def arm():
    return load_robot("armar6", "right")


def test_world_and_base_frames_round_trip_for_points_and_poses(arm):
    assert torch.equal(arm.T_base_world, base_from_world(arm))
    assert torch.allclose(arm.T_world_base @ arm.T_base_world, torch.eye(4, dtype=torch.float64), atol=1e-12)
    points = torch.randn(5, 2, 3, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    assert torch.allclose(arm.to_world(arm.from_world(points)), points, atol=1e-12)
    q = torch.zeros(3, arm.dof, dtype=torch.float64)
    T_base_hand = arm.link_pose(q, "hand_fixed_r1")  # (3, 4, 4)
    T_world_hand = arm.to_world(T_base_hand)
    assert torch.allclose(T_world_hand[:, :3, 3], arm.to_world(T_base_hand[:, :3, 3]), atol=1e-12)
    assert torch.allclose(arm.from_world(T_world_hand), T_base_hand, atol=1e-12)
    assert arm.to_world(points.float()).dtype == torch.float32


def test_a_frame_map_refuses_other_shapes(arm):
    with pytest.raises(ConfigurationError, match=r"points \(\.\.\., 3\) or poses \(\.\.\., 4, 4\); got shape \(2, 2\)"):
        arm.to_world(torch.zeros(2, 2, dtype=torch.float64))
    with pytest.raises(ConfigurationError, match="floating-point tensor"):
        arm.from_world([0.7, 0.0, 0.8])
