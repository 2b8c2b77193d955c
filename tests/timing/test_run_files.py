"""The executable trajectory as written: within the limits when recomputed from its files
alone, the same path as the human timing, and retimed again from a run's files."""

import numpy as np
import pytest
import torch

from geodesic_transfer.cli import main
from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.evaluation.scores import Trajectory, score_trajectory
from geodesic_transfer.pipeline.experiment import run_experiment
from geodesic_transfer.pipeline.outputs import write_outputs
from geodesic_transfer.pipeline.retime_run import retime_run
from geodesic_transfer.resources import CONFIG_DIR
from geodesic_transfer.scene import Scene
from tests.timing.oracle import recomputed_ratios

TOLERANCE = 1.001


def table_config(timing: str = "both", variants=("kinetic",)):
    raw = load_experiment(CONFIG_DIR / "table.yaml")
    from dataclasses import replace

    return replace(
        raw,
        variants={v: raw.variants[v] for v in variants},
        evaluation=replace(raw.evaluation, mesh_check=False),
        timing=timing,
    )


@pytest.fixture(scope="module")
def table_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("table")
    result = run_experiment(table_config(variants=("kinetic", "collision_ik")), log=lambda m: None)
    write_outputs(result, out)
    return result, out


def test_executable_files_are_within_the_limits(table_run):
    result, out = table_run
    ratios = recomputed_ratios(out / "trajectory_kinetic_executable.npz", result.arm)
    assert ratios["velocity"] <= TOLERANCE and ratios["acceleration"] <= TOLERANCE and ratios["torque"] <= TOLERANCE
    assert ratios["velocity"] > 0.9  # time-optimal: the robot moves at its limits somewhere
    assert ratios["stored_torque_error"] < 1e-8 and ratios["at_rest"] < 1e-9
    scores = result.variants["kinetic"].scores
    assert scores["executable_duration_s"] == pytest.approx(ratios["duration"], abs=1e-4)
    assert scores["duration_ratio"] == pytest.approx(ratios["duration"] / 2.0, abs=1e-4)
    # the human timing (2 s) is not executable and says so: acceleration above its limits
    assert not scores["human_timing_executable"] and scores["acceleration_limit_ratio"] > 1
    # CollisionIK has no geodesic to retime: human-timed scores only
    assert "executable_duration_s" not in result.variants["collision_ik"].scores
    assert not (out / "trajectory_collision_ik_executable.npz").exists()
    header = (out / "trajectory_kinetic_executable.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time_s" and len(header) == 1 + 4 * result.arm.dof


def test_path_only_scores_are_the_same_for_both_timings(table_run):
    """Retiming keeps the path: what depends on the path alone (l_M, the deepest joint-limit
    excursion, the hand path, the end points), recomputed on the executable samples, equals
    the human-timed value up to the sampling of the same curve. (Percentages of samples weigh
    the path by the time spent on it, so they are timing-dependent; scores.json reports them
    once, on the human-timed samples.)"""
    result, _ = table_run
    v = result.variants["kinetic"]
    ex = v.timings.executable
    path_only = Scene(result.arm)  # no regions, key poses or human reference: the path alone
    human, human_series = score_trajectory(Trajectory(v.times, v.q, v.qd, v.segment_starts), path_only)
    executable, exec_series = score_trajectory(Trajectory(ex.times, ex.q, ex.qd), path_only)
    assert human["length_kinetic"] == pytest.approx(v.scores["length_kinetic"], abs=1e-4)
    assert executable["length_kinetic"] == pytest.approx(human["length_kinetic"], rel=2e-3)
    deepest_h = float(human_series["joint_margin"].min())
    deepest_e = float(exec_series["joint_margin"].min())
    assert deepest_h < 0 and deepest_e == pytest.approx(deepest_h, abs=2e-3)  # M alone crosses a limit
    hand_h = result.arm.link_pose(v.q)[:, :3, 3]
    hand_e = result.arm.link_pose(ex.q)[:, :3, 3]
    assert torch.cdist(hand_e, hand_h).min(-1).values.max() < 0.01  # 100 Hz samples of the same path
    assert torch.allclose(ex.q[0], v.q[0]) and torch.allclose(ex.q[-1], v.q[-1])


def test_timing_choice_and_retiming_an_earlier_run(tmp_path, table_run):
    result, out = table_run
    human = run_experiment(table_config("human"), log=lambda m: None)
    assert "executable_duration_s" not in human.variants["kinetic"].scores
    assert human.variants["kinetic"].scores["acceleration_limit_ratio"] > 1  # still reported
    write_outputs(human, tmp_path)
    assert not (tmp_path / "trajectory_kinetic_executable.npz").exists()
    # retime the human-timed run from its files (no solve): the same executable trajectory
    report = retime_run(tmp_path, log=lambda m: None)
    assert report["kinetic"]["executable_duration_s"] == pytest.approx(
        result.variants["kinetic"].scores["executable_duration_s"], abs=1e-3
    )
    with np.load(tmp_path / "trajectory_kinetic_executable.npz") as a:
        with np.load(out / "trajectory_kinetic_executable.npz") as b:
            assert a["q"].shape == b["q"].shape and np.abs(a["q"] - b["q"]).max() < 1e-9
            assert np.array_equal(a["knots"], b["knots"])
    (tmp_path / "trajectory_kinetic_executable.npz").unlink()
    assert main(["--quiet", "retime", str(tmp_path), "--variants", "kinetic"]) == 0  # the command
    assert (tmp_path / "trajectory_kinetic_executable.npz").is_file()
    assert main(["--quiet", "retime", str(tmp_path), "--variants", "nope"]) == 2
    limits_only = run_experiment(table_config("limits"), log=lambda m: None)
    write_outputs(limits_only, tmp_path / "limits")
    assert (tmp_path / "limits" / "trajectory_kinetic_executable.npz").exists()
    assert not (tmp_path / "limits" / "trajectory_kinetic.npz").exists()


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("timing", "fast", r"timing: 'fast' is not allowed; choose one of 'human' \| 'limits' \| 'both'"),
        (("robot", "acceleration_limits"), 0.0, r"robot.acceleration_limits: must be finite and > 0"),
        (("robot", "acceleration_limits"), [1.0, -1.0], r"robot.acceleration_limits\[1\]: must be finite and > 0"),
        (("robot", "gravity"), [0.0, 9.81], r"robot.gravity: must be 3 finite numbers"),
        (("robot", "effort_limits"), "none", r"robot.effort_limits: 'none' is not allowed"),
    ],
)
def test_timing_settings_are_checked_when_the_config_loads(key, value, message):
    from geodesic_transfer.config.strict import load_yaml

    raw = load_yaml(CONFIG_DIR / "table.yaml")
    if isinstance(key, tuple):
        raw.setdefault(key[0], {})[key[1]] = value
    else:
        raw[key] = value
    with pytest.raises(ConfigFileError, match=message):
        load_experiment(raw)


def test_wrong_number_of_acceleration_limits_is_bad_input():
    from dataclasses import replace

    from geodesic_transfer.pipeline.executable import limits_from_config
    from geodesic_transfer.robot import load_robot

    config = table_config()
    config = replace(config, robot=replace(config.robot, acceleration_limits=[1.0, 2.0]))
    with pytest.raises(ConfigFileError, match=r"robot: acceleration limit: 2 values given for 8 joints"):
        limits_from_config(load_robot("armar6", "right"), config)


def test_recording_shows_the_executable_trajectory_on_its_own_timeline(tmp_path, table_run):
    from geodesic_transfer.pipeline.recording import record_experiment
    from geodesic_transfer.visualization.entities import EXECUTABLE_TIME, entity_path
    from geodesic_transfer.visualization.replay import read_recording

    result, _ = table_run
    record_experiment(result, tmp_path)
    summary = read_recording(tmp_path / "recording.rrd")
    executable = result.variants["kinetic"].timings.executable
    assert summary.timelines[EXECUTABLE_TIME].end == pytest.approx(executable.duration, abs=1e-6)
    ratio = summary.entities[entity_path("timing", variant="kinetic", name="velocity_ratio")]
    assert ratio.component_rows("Scalars:scalars", EXECUTABLE_TIME) == len(executable.times)
