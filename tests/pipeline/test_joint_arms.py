"""The joint transfer of a two-handed motion: both arms as one 16-joint geodesic per segment
between the union of both arms' key times, certified on the joint model."""

import pytest
import torch

from geodesic_transfer.config.transfer import arm_configs, transfer_mapping
from geodesic_transfer.pipeline.joint_arms import arm_arm_regions, run_two_arms
from geodesic_transfer.pipeline.keys import motion_segmentation, scene_motion
from geodesic_transfer.resources import TRANSFER_CONFIG, shipped_config


@pytest.fixture(scope="module")
def trial75(shared_data):
    motion = shared_data / "kit" / "Trial_75.xml"
    base = transfer_mapping(
        shipped_config(TRANSFER_CONFIG),
        motion,
        variants="kinetic,inv",
        overrides=["scene.motion.end_frame=240"],
    )
    configs = arm_configs(base, "both")
    return configs, run_two_arms(configs, log=lambda message: None)


def test_one_geodesic_per_common_segment(trial75):
    configs, result = trial75
    model, keys = result.model, result.scene.key_configurations
    assert model.dof == 16 and keys.q.shape[1] == 16
    motion = scene_motion(configs["right"], configs["right"].existing_motion_path())
    union = sorted({b for side in ("right", "left") for b in motion_segmentation(configs[side], motion).boundaries})
    assert len(keys.q) == len(union)
    assert torch.allclose(keys.times, (torch.tensor(union, dtype=torch.float64) - union[0]) / motion.frame_rate)
    for side, part in (("right", slice(0, 8)), ("left", slice(8, 16))):
        view = result.views[side]
        assert torch.equal(view.keys.q, keys.q[:, part])  # each arm's IK at the common key frames
        for name, joint in result.variants.items():
            assert torch.equal(view.variants[name].q, joint.q[:, part])
            assert view.variants[name].scores["solved_with"] == "both arms"
    assert len(arm_arm_regions(result.scene)) == 77


def test_joint_solve_is_certified_without_violations(trial75):
    _, result = trial75
    inv = result.variants["inv"].scores
    assert inv["certified"] is True
    assert inv["joint_limit_violation_pct"] == 0.0
    assert inv["self_collision_pct"] == 0.0
    assert inv["arm_arm_collision_pct"] == 0.0
    assert inv["obstacle_collision_pct"] == 0.0
    report = result.report
    assert report["mode"] == "joint" and report["dof"] == 16 and report["arm_arm_regions"] == 77
    assert report["variants"]["inv"]["certified"] is True
    assert not result.uncertified()
