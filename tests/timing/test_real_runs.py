"""Executable trajectories of the shipped experiments and of KIT recordings no config uses:
within the robot's limits when recomputed from the written files alone (finite differences
of q, pinocchio rnea). The path's variant does not matter to the retiming; M (kinetic)
solves fastest."""

import json
from dataclasses import replace

import pytest
import yaml

from geodesic_transfer.cli import main
from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.pipeline.experiment import build_arm, run_experiment
from geodesic_transfer.pipeline.outputs import write_outputs
from geodesic_transfer.pipeline.reproduce import EXPERIMENTS
from geodesic_transfer.resources import CONFIG_DIR
from tests.timing.oracle import recomputed_ratios

# key poses moved out of self-collision miss their hand targets by a few mm (warned; not ours to test)
pytestmark = pytest.mark.filterwarnings("ignore::geodesic_transfer.retarget.ik.ReachabilityWarning")
TOLERANCE = 1.001
UNUSED_RECORDINGS = (
    "take_book_from_shelf_right_arm_02",
    "take_book_from_shelf_right_arm_03",
    "hand_to_mouth_right_arm_01",
    "hand_to_mouth_right_arm_03",
)


def _check(run_dir, arm, scores):
    ratios = recomputed_ratios(run_dir / "trajectory_kinetic_executable.npz", arm)
    assert ratios["velocity"] <= TOLERANCE and ratios["acceleration"] <= TOLERANCE and ratios["torque"] <= TOLERANCE
    assert max(ratios["velocity"], ratios["acceleration"], ratios["torque"]) > 0.95  # time-optimal
    assert scores["executable_duration_s"] == pytest.approx(ratios["duration"], abs=1e-4)
    assert scores["torque_limit_ratio"] > 0  # the human timing's torque is reported too
    return ratios


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in EXPERIMENTS if n != "table"])  # table: test_run_files
def test_shipped_experiment_executable_within_limits(name, tmp_path, shared_data):
    config = load_experiment(CONFIG_DIR / f"{name}.yaml", data_dir=shared_data)
    config = replace(
        config,
        variants={"kinetic": config.variants["kinetic"]},
        evaluation=replace(config.evaluation, mesh_check=False),
    )
    result = run_experiment(config, log=lambda m: None)
    write_outputs(result, tmp_path)
    _check(tmp_path, result.arm, result.variants["kinetic"].scores)


@pytest.mark.slow
@pytest.mark.parametrize("recording", UNUSED_RECORDINGS)
def test_unused_kit_recording_executable_within_limits(recording, tmp_path, shared_data):
    raw = yaml.safe_load((CONFIG_DIR / "transfer.yaml").read_text())
    raw["evaluation"] = {"mesh_check": False}
    config = tmp_path / "transfer.yaml"
    config.write_text(yaml.safe_dump(raw))
    out = tmp_path / "run"
    args = ["--quiet", "transfer", f"kit/{recording}.xml", "--variants", "kinetic", "--config", str(config)]
    assert main([*args, "--data-dir", str(shared_data), "--out", str(out), "--no-record"]) == 0
    scores = json.loads((out / "scores.json").read_text())["variants"]["kinetic"]
    _check(out, build_arm(load_experiment(out / "config.yaml")), scores)
    assert not scores["human_timing_executable"] and scores["duration_ratio"] > 1
