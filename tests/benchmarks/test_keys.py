"""The key-configuration benchmark (``geodesic-transfer benchmark --keys``) and what its stored
figures (docs/bench_keys.json) say about the retarget defaults."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from geodesic_transfer.benchmarks import keys as bench
from geodesic_transfer.cli import main
from geodesic_transfer.config.experiment import RetargetConfig
from geodesic_transfer.robot import load_robot
from geodesic_transfer.scene import KeyConfigurations

STORED = Path(__file__).resolve().parents[2] / "docs" / "bench_keys.json"
OLD_DEFAULTS = {"orientation": False, "joint_margin": 0.02, "nearness_regularization": 0.0}


class _Poses:
    def __init__(self, orientations):
        self.orientations_robot = orientations


def test_key_figures_on_three_keys():
    arm = load_robot("armar6", "right")
    margin = 0.02
    q = torch.zeros(3, arm.dof, dtype=torch.float64)
    q[:, 4] = 1.0  # t56's range is [0, 2.51]: 0 would lie outside the margin's box
    q[1, -1], q[2, -1] = 0.5, -0.25  # t8: steps 0.5 and 0.75
    q[2, -2] = float(arm.lower[-2]) + margin  # t78 on the margin at the last key
    T = arm.link_pose(q)
    keys = KeyConfigurations(q, torch.arange(3.0), T[:, :3, 3].clone(), 100.0, info={"keyposes": _Poses(T[:, :3, :3])})
    figures = bench.key_figures(arm, keys, margin)
    assert figures["wrist_joints"] == ["arm_t78_joint_r1", "arm_t8_joint_r1"]
    step = float(arm.lower[-2]) + margin
    assert figures["wrist_travel_rad"] == pytest.approx(0.5 + 0.75 + abs(step), abs=1e-3)
    assert figures["wrist_step_max_rad"] == pytest.approx(max(0.75, abs(step)), abs=1e-3)
    assert figures["keys_on_margin"] == 1 and figures["keys"] == 3
    assert figures["keypose_position_error_mm"] == {"mean": 0.0, "max": 0.0}
    assert figures["keypose_orientation_error_deg"]["max"] < 1e-3


def test_stored_figures_support_the_defaults():
    """docs/bench_keys.json was measured with today's defaults, and they keep the rule they
    were adopted by: no motion's key-pose position error more than 5 mm above the old defaults'
    (0.02 rad margin, no regularisation), less wrist travel summed over the motions, inv
    certified and M's velocity ratio no higher on any solved motion."""
    report = json.loads(STORED.read_text())
    defaults = RetargetConfig()
    assert report["defaults"]["joint_margin"] == defaults.joint_margin
    assert report["defaults"]["nearness_regularization"] == defaults.nearness_regularization
    assert report["defaults"]["orientation"] == defaults.orientation
    chosen = report["default_setting"]
    old = next(label for label, s in report["settings"].items() if s == OLD_DEFAULTS)
    assert set(report["motions"]) == set(bench.MOTIONS)
    assert chosen in report["solved_settings"] and old in report["solved_settings"]
    travel = {label: 0.0 for label in (chosen, old)}
    for name, per_setting in report["motions"].items():
        new, before = per_setting[chosen], per_setting[old]
        assert new["keypose_position_error_mm"]["max"] <= before["keypose_position_error_mm"]["max"] + 5.0, name
        assert new["inv_certified"] is True, name
        assert new["velocity_limit_ratio"]["kinetic"] <= before["velocity_limit_ratio"]["kinetic"], name
        for label in travel:
            travel[label] += per_setting[label]["wrist_travel_rad"]
    assert travel[chosen] < travel[old]


@pytest.mark.realdata
@pytest.mark.filterwarnings("ignore:key configuration.*moved out of collision:UserWarning")
def test_default_reaching_keys_travel_less_and_keep_the_margin(shared_data):
    """On the reaching keys the default's wrist travel is not above the old defaults' and its
    key-pose error at most 5 mm above; every IK solution lies inside the limits by the margin
    (the keys moved out of self-collision afterwards, by at least 1 mm)."""
    segmentation = bench.motion_segmentation("reaching", shared_data)
    default = {k: getattr(RetargetConfig(), k) for k in OLD_DEFAULTS}
    new = bench.measure("reaching", default, solve=False, data_dir=shared_data, segmentation=segmentation)
    old = bench.measure("reaching", OLD_DEFAULTS, solve=False, data_dir=shared_data, segmentation=segmentation)
    assert new["wrist_travel_rad"] <= old["wrist_travel_rad"]
    assert new["keypose_position_error_mm"]["max"] <= old["keypose_position_error_mm"]["max"] + 5.0
    assert new["keys"] == old["keys"] == 14
    from geodesic_transfer.config.loading import load_shipped_experiment
    from geodesic_transfer.pipeline.experiment import prepare_scene

    config = load_shipped_experiment("reaching", mesh_check=False, data_dir=shared_data)
    scene = prepare_scene(config, log=lambda m: None, segmentation=segmentation)
    arm, margin = scene.arm, config.retarget.joint_margin
    ik = scene.keys.info["robot_keys"].q
    assert bool((ik >= arm.lower + margin - 1e-9).all() and (ik <= arm.upper - margin + 1e-9).all())
    q = scene.keys.q
    assert bool((q >= arm.lower + 1e-3 - 1e-9).all() and (q <= arm.upper - 1e-3 + 1e-9).all())


@pytest.mark.slow
@pytest.mark.realdata
@pytest.mark.filterwarnings("ignore:key configuration.*moved out of collision:UserWarning")
def test_keys_benchmark_command_on_one_motion(tmp_path, shared_data, monkeypatch):
    monkeypatch.setattr(bench, "MOTIONS", ("hand_to_mouth",))
    settings = {"off": OLD_DEFAULTS, "off+reg0.01": {**OLD_DEFAULTS, "nearness_regularization": 0.01}}
    monkeypatch.setattr(bench, "SETTINGS", settings)
    monkeypatch.setattr(bench, "SOLVED", ("off",))
    out = tmp_path / "keys.json"
    assert main(["-q", "benchmark", "--keys", "--data-dir", str(shared_data), "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["benchmark"] == "keys" and report["solved_settings"] == ["off"]
    figures = report["motions"]["hand_to_mouth"]
    assert set(figures) == set(settings)
    assert figures["off"]["keys"] == 12 and figures["off"]["inv_certified"] is True
    assert figures["off"]["velocity_limit_ratio"]["kinetic"] > 0
    assert figures["off"]["inv_length_ratio_to_kinetic"] >= 1.0
    assert "velocity_limit_ratio" not in figures["off+reg0.01"]
