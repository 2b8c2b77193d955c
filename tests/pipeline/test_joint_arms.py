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


def test_arms_crossing_both_is_certified_where_m_runs_the_arms_into_each_other(tmp_path):
    import json

    from geodesic_transfer.cli import main

    out = tmp_path / "acb"
    assert main(["-q", "experiment", "arms_crossing_both", "--out", str(out), "--no-record"]) == 0
    report = json.loads((out / "two_arms.json").read_text())
    kinetic, inv = report["variants"]["kinetic"], report["variants"]["inv"]
    assert kinetic["arm_arm_collision_pct"] > 10  # M's geodesic: the right hand through the left wrist
    assert inv["certified"] is True
    assert inv["joint_limit_violation_pct"] == inv["self_collision_pct"] == inv["arm_arm_collision_pct"] == 0.0
    assert inv["arm_arm_min_distance_m"] > 0
    assert (out / "right" / "scores.json").is_file() and (out / "left" / "scores.json").is_file()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"goal": {"joints": [0.0] * 8}}, "scene.goal.joints: with robot.arm 'both' give 16 joint values"),
        ({"other_arm": [0.0] * 8}, "robot.other_arm: with robot.arm 'both' both arms move"),
        ({"variants": {"cik": {"metric": "collision_ik"}}}, "variants.cik: CollisionIK tracks one hand"),
    ],
)
def test_a_two_arm_experiment_refuses_what_it_cannot_do(change, message):
    import yaml

    from geodesic_transfer.config.loading import load_experiment
    from geodesic_transfer.errors import ConfigFileError

    config = yaml.safe_load(shipped_config("arms_crossing_both").read_text())
    if "goal" in change:
        config["scene"]["goal"] = change["goal"]
    if "other_arm" in change:
        config["robot"]["other_arm"] = change["other_arm"]
    if "variants" in change:
        config["variants"] = change["variants"]
    with pytest.raises(ConfigFileError, match=message.replace("(", r"\(")):
        load_experiment(config)
