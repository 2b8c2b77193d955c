"""End to end on the table and arms-crossing scenes (paper Tables I and II)."""

import json
import re

import numpy as np
import pytest
import torch
import yaml

from geodesic_transfer.cli import main
from geodesic_transfer.evaluation.scores import COMPARISON_KEYS, SCORE_KEYS
from geodesic_transfer.resources import SYNTHETIC_CLIP, shipped_config
from geodesic_transfer.robot import load_robot

SYNTHETIC = str(SYNTHETIC_CLIP)


@pytest.fixture(scope="module")
def table_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("table")
    code = main(["--quiet", "experiment", "table", "--out", str(out), "--overwrite"])
    return code, out


@pytest.mark.slow
def test_table_scene_scores_and_files(table_run):
    code, out = table_run
    assert code == 0
    scores = json.loads((out / "scores.json").read_text())["variants"]
    assert set(scores) == {"kinetic", "exp", "inv_paper", "inv", "collision_ik"}
    timing = {  # the scores of both timings (geodesic_transfer.pipeline.executable)
        "human_duration_s",
        "acceleration_limit_ratio",
        "torque_limit_ratio",
        "human_timing_executable",
        "executable_duration_s",
        "duration_ratio",
        "executable_velocity_limit_ratio",
        "executable_acceleration_limit_ratio",
        "executable_torque_limit_ratio",
        "retime_seconds",
    }
    for name, variant in scores.items():
        assert set(SCORE_KEYS) | set(COMPARISON_KEYS) <= set(variant), name
        assert set(variant) - set(SCORE_KEYS) - set(COMPARISON_KEYS) <= timing, name
    inv, m = scores["inv"], scores["kinetic"]
    assert inv["certified"] is True
    assert inv["joint_limit_violation_pct"] == 0 and inv["self_collision_pct"] == 0
    assert inv["obstacle_collision_pct"] == 0 and inv["min_distance_m"] > 0
    assert m["obstacle_collision_pct"] > 10  # the M geodesic goes through the table
    assert inv["length_kinetic"] > m["length_kinetic"]  # the detour costs kinetic length
    # relative to M the detour stays close to M's path; the paper's setting goes far around
    assert inv["length_ratio_to_kinetic"] < 1.1 < scores["inv_paper"]["length_ratio_to_kinetic"]
    for name in (
        "config.yaml",
        "joints.png",
        "hand_paths.png",
        "recording.rrd",
        "trajectory_inv.npz",
        "trajectory_inv.csv",
    ):
        assert (out / name).stat().st_size > 0, name
    data = np.load(out / "trajectory_inv.npz")
    assert data["q"].shape == (201, 8) and list(data["joint_names"])[0] == "arm_t12_joint_r1"
    # the run directory alone gives the joint-limit score: its limits are recorded with it
    limits = json.loads((out / "scores.json").read_text())["joint_limits"]
    for name, variant in scores.items():
        trajectory = np.load(out / f"trajectory_{name}.npz")
        assert trajectory["lower"].tolist() == limits["lower"] and trajectory["upper"].tolist() == limits["upper"]
        q = trajectory["q"]
        outside = ((q < trajectory["lower"]) | (q > trajectory["upper"])).any(-1).mean() * 100
        assert outside == pytest.approx(variant["joint_limit_violation_pct"], abs=0.01), name
    # CollisionIK starts where the robot is: at the scene's start configuration
    start = yaml.safe_load(open(shipped_config("table")))["scene"]["start"]["joints"]
    assert np.load(out / "trajectory_collision_ik.npz")["q"][0] == pytest.approx(start, abs=1e-12)
    header = (out / "trajectory_inv.csv").read_text().splitlines()[0]
    assert header.startswith("time_s,arm_t12_joint_r1")
    assert not list(out.glob(".*.tmp")), "no half-written files are left"


@pytest.mark.slow
def test_arms_crossing_m_crosses_limits_and_collides(tmp_path):
    code = main(["--quiet", "experiment", "arms_crossing", "--out", str(tmp_path), "--no-record"])
    assert code == 0
    scores = json.loads((tmp_path / "scores.json").read_text())["variants"]
    assert scores["kinetic"]["joint_limit_violation_pct"] > 0
    assert scores["kinetic"]["self_collision_pct"] > 0
    inv = scores["inv"]
    assert inv["certified"] and inv["joint_limit_violation_pct"] == 0 and inv["self_collision_pct"] == 0


def test_a_variant_continues_from_an_earlier_variants_geodesics():
    """``initial_guess: inv``: the compact-support barrier starts from the inverse barrier's
    certified paths (its first energy is its metric's energy of those paths) instead of the
    straight line, and ends lower (arms crossing: 2.91 against 3.28, l_M 1.88 against 1.91)."""
    from geodesic_transfer.config.loading import load_experiment
    from geodesic_transfer.geodesics.spline import spline_basis
    from geodesic_transfer.pipeline.experiment import prepare_scene, run_experiment
    from geodesic_transfer.pipeline.variants import build_metric

    raw = yaml.safe_load(open(shipped_config("arms_crossing")))
    compact = {"metric": "barrier", "barrier": "compact", "sigma": 1.0, "d0": 0.2}
    raw["variants"] = {
        "inv": raw["variants"]["inv_paper"],  # the long-range inverse barrier, from the straight line
        "compact": compact,
        "continued": {**compact, "initial_guess": "inv"},
    }
    raw["evaluation"] = {"mesh_check": False}
    config = load_experiment(raw)
    result = run_experiment(config, log=lambda m: None)
    inv, alone, continued = (result.variants[v] for v in ("inv", "compact", "continued"))
    scene = prepare_scene(config, log=lambda m: None)
    metric = build_metric(scene.arm, config.variants["continued"], scene.self_provider, scene.obstacle_provider)
    K, N = config.solver.num_control_points, config.solver.num_samples
    A0, A1, _ = spline_basis(K, (torch.arange(N, dtype=torch.float64) + 0.5) / N)
    knots = torch.cat([result.keys.q[:1, None], inv.control_points, result.keys.q[1:, None]], 1)
    with torch.no_grad():
        start = metric.curve_energy(A0 @ knots, A1 @ knots, torch.full((N,), 1.0 / N, dtype=torch.float64))
    assert float(continued.energy_history[0, 0]) == pytest.approx(float(start[0]), rel=1e-12)
    assert float(continued.energy_history[0, 0]) != pytest.approx(float(alone.energy_history[0, 0]), rel=1e-3)
    final = lambda r: float(r.energy_history[-1].nan_to_num(nan=torch.inf).min())  # noqa: E731
    assert final(continued) < 0.95 * final(alone)
    assert continued.scores["certified"] and continued.scores["self_collision_pct"] == 0
    assert continued.scores["length_kinetic"] < alone.scores["length_kinetic"]


def test_several_starts_go_to_the_source_of_a_continuation():
    """With solver.starts = 2 the table's M geodesic is solved from two bent lines (the better
    kept) and the inverse barrier, which continues from it, from that one path."""
    from geodesic_transfer.config.loading import load_experiment
    from geodesic_transfer.pipeline.experiment import run_experiment

    raw = yaml.safe_load(open(shipped_config("table")))
    raw["variants"] = {v: raw["variants"][v] for v in ("kinetic", "inv")}
    raw["solver"] = {"starts": 2, "max_iterations": 3, "refinements": 0}
    raw["evaluation"] = {"mesh_check": False}
    result = run_experiment(load_experiment(raw), log=lambda m: None)
    assert result.variants["inv"].scores["geodesics"] == 1
    assert result.variants["inv"].control_points.shape == result.variants["kinetic"].control_points.shape


def test_cli_refuses_existing_output_and_missing_files(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("x")
    assert main(["experiment", "table", "--out", str(tmp_path)]) == 2
    assert "exists and is not empty; pass --overwrite" in capsys.readouterr().err
    assert (tmp_path / "keep.txt").read_text() == "x"
    assert main(["experiment", "configs/nope.yaml", "--out", str(tmp_path / "new")]) == 2
    assert "config file 'configs/nope.yaml' does not exist" in capsys.readouterr().err
    assert main(["transfer", str(tmp_path / "missing.xml"), "--out", str(tmp_path / "t")]) == 2
    assert "motion file" in capsys.readouterr().err
    (tmp_path / "take.c3d").write_bytes(bytes(512))
    assert main(["transfer", str(tmp_path / "take.c3d"), "--out", str(tmp_path / "c")]) == 2
    assert "is a C3D marker file" in capsys.readouterr().err
    assert not (tmp_path / "t").exists() and not (tmp_path / "c").exists()  # bad input writes nothing
    assert main(["replay", str(tmp_path / "nothing")]) == 2


def test_an_uncertified_strict_barrier_variant_is_a_solver_failure(tmp_path, capsys):
    """Exit code 3 from ``experiment`` and from ``reproduce``'s runner: one iteration cannot
    certify the inverse-barrier table path; the reasons are printed and written."""
    from geodesic_transfer.config.loading import load_experiment
    from geodesic_transfer.pipeline.reproduce import run_many

    raw = yaml.safe_load(open(shipped_config("table")))
    raw["variants"] = {"inv": dict(raw["variants"]["inv"], initial_guess=None)}  # from the straight line
    raw["solver"] = {"max_iterations": 1, "refinements": 0}
    raw["evaluation"] = {"mesh_check": False}
    (tmp_path / "short.yaml").write_text(yaml.safe_dump(raw))
    code = main(["--quiet", "experiment", str(tmp_path / "short.yaml"), "--out", str(tmp_path / "run"), "--no-record"])
    assert code == 3
    err = capsys.readouterr().err
    assert "solver failure: table: variant 'inv' is not certified: " in err and "iterations" in err
    assert json.loads((tmp_path / "run" / "scores.json").read_text())["variants"]["inv"]["certified"] is False
    code = run_many({"table": load_experiment(raw)}, tmp_path / "many", log=lambda m: None, record=False)
    assert code == 3
    assert "inv" in json.loads((tmp_path / "many" / "scores.json").read_text())["uncertified"]["table"]


@pytest.mark.slow
def test_recording_of_a_run_reads_back(table_run):
    """The run's recording.rrd verifies headless and holds every stage with the right counts."""
    import subprocess
    import sys
    from pathlib import Path

    from geodesic_transfer.visualization.replay import read_recording

    code, out = table_run
    rrd = out / "recording.rrd"
    rerun = Path(sys.executable).parent / "rerun"
    subprocess.run([str(rerun), "rrd", "verify", str(rrd)], check=True, capture_output=True)
    summary = read_recording(rrd)
    assert {"motion_time", "iteration"} <= set(summary.timelines)
    assert summary.variants == ["kinetic", "exp", "inv_paper", "inv", "collision_ik"]  # the run's order
    trajectory = np.load(out / "trajectory_inv.npz")
    steps = len(trajectory["times"])
    link = summary.entities["robot/inv/links/arm_t56_r1"]
    assert link.frames["motion_time"] == steps
    assert summary.entities["metric/inv/min_obstacle_distance"].frames["motion_time"] == steps
    assert summary.entities["metric/inv/joint_margin/arm_t12_joint_r1"].frames["motion_time"] == steps
    assert summary.entities["solver/inv/energy"].frames["iteration"] >= 2
    for term in ("joint_limits", "self", "obstacle"):  # barrier values of every term per step
        assert summary.entities[f"metric/inv/barrier/{term}"].frames["motion_time"] == steps
    assert not any(path.startswith("metric/kinetic/barrier") for path in summary.entities)
    assert "world/obstacles/boxes" in summary.entities and "scores" in summary.entities
    assert "robot/inv/links/arm_t56_r1/capsules" in summary.entities


def test_total_energy_counts_converged_geodesics_with_their_last_energy():
    import torch

    from geodesic_transfer.pipeline.recording import total_energy

    nan = float("nan")
    history = torch.tensor([[4.0, 10.0], [3.0, 8.0], [nan, 7.0], [nan, nan]], dtype=torch.float64)
    assert total_energy(history).tolist() == [14.0, 11.0, 10.0, 10.0]


@pytest.mark.filterwarnings("ignore::geodesic_transfer.retarget.ik.ReachabilityWarning")  # the idle left arm
def test_transfer_both_arms_sequential_writes_each_arm_and_the_two_arm_check(tmp_path):
    out = tmp_path / "both"
    code = main(["--quiet", "transfer", SYNTHETIC, "--arm", "both", "--sequential", "--variants", "kinetic",
                 "--out", str(out), "--no-record"])  # fmt: skip
    assert code == 0
    for side in ("right", "left"):
        scores = json.loads((out / side / "scores.json").read_text())
        assert set(scores["variants"]) == {"kinetic"}
        assert yaml.safe_load((out / side / "config.yaml").read_text())["robot"]["arm"] == side
        assert (out / side / "trajectory_kinetic.npz").exists()
    two = json.loads((out / "two_arms.json").read_text())
    check = two["variants"]["kinetic"]
    assert check["instants"] > 100
    assert check["arm_arm_min_distance_m"] > 0  # the synthetic reach keeps the arms apart
    assert check["arm_arm_collision_pct"] == 0.0
    assert "held at its rest configuration" in two["note"]


@pytest.mark.filterwarnings("ignore::geodesic_transfer.retarget.ik.ReachabilityWarning")  # the idle left arm
def test_transfer_both_arms_solves_them_jointly(tmp_path):
    """`--arm both` (default: joint): one 16-joint geodesic per common segment; the views of
    each arm, the joint trajectory and the joint certificate in two_arms.json."""
    out = tmp_path / "joint"
    code = main(["--quiet", "transfer", SYNTHETIC, "--arm", "both", "--variants", "kinetic,inv",
                 "--out", str(out), "--no-record"])  # fmt: skip
    assert code == 0
    two = json.loads((out / "two_arms.json").read_text())
    assert two["mode"] == "joint" and two["dof"] == 16 and two["arm_arm_regions"] == 77
    inv = two["variants"]["inv"]
    assert inv["certified"] is True
    assert inv["joint_limit_violation_pct"] == inv["self_collision_pct"] == inv["arm_arm_collision_pct"] == 0.0
    header = (out / "joint_trajectory_inv.csv").read_text().splitlines()[0].split(",")
    assert len(header) == 17 and header[0] == "time_s"
    for side in ("right", "left"):
        scores = json.loads((out / side / "scores.json").read_text())["variants"]["inv"]
        assert scores["solved_with"] == "both arms" and scores["certified"] is True
        rows = (out / side / "trajectory_inv.csv").read_text().splitlines()
        assert len(rows[0].split(",")) == 9 and len(rows) == inv["instants"] + 1


@pytest.mark.slow
def test_render_run_draws_the_run_and_refuses_what_it_lacks(table_run, tmp_path):
    """scripts/render_run.py's renderer: a PNG of the asked size with every variant's hand path
    in its plot colour; a directory without config.yaml or without the variant is refused."""
    from PIL import Image

    from geodesic_transfer.errors import RunDirectoryError
    from geodesic_transfer.evaluation.style import STYLE
    from geodesic_transfer.pipeline.render_run import render_run

    _, out = table_run
    png = render_run(out, tmp_path / "run.png", variant="inv", instants=2, size=(900, 400))
    with Image.open(png) as image:
        assert image.size == (900, 400)
        pixels = np.asarray(image.convert("RGB")).reshape(-1, 3).astype(int)
    for name in ("kinetic", "inv", "collision_ik"):  # each hand path is drawn in its colour
        rgb = np.array([int(STYLE[name]["color"][i : i + 2], 16) for i in (1, 3, 5)])
        assert (np.abs(pixels - rgb).max(-1) <= 12).sum() > 50, name
    with pytest.raises(RunDirectoryError, match="no trajectory of variant 'nope'.*it has: collision_ik, exp"):
        render_run(out, tmp_path / "x.png", variant="nope")
    with pytest.raises(RunDirectoryError, match="no config.yaml"):
        render_run(tmp_path, tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def _kinetic_table(tmp_path, variants=("kinetic",)) -> str:
    raw = yaml.safe_load(open(shipped_config("table")))
    raw["variants"] = {name: {"metric": "kinetic"} for name in variants}
    raw["evaluation"] = {"mesh_check": False}
    raw.pop("paper")
    path = tmp_path / f"table_{len(variants)}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


def test_overwrite_leaves_only_the_new_run(tmp_path):
    """--overwrite of an earlier run with more variants and a recording: the other variants'
    trajectories and the recording (not written this time) are removed."""
    out = tmp_path / "run"
    assert main(["--quiet", "experiment", _kinetic_table(tmp_path, ("kinetic", "again")), "--out", str(out)]) == 0
    assert (out / "trajectory_again.npz").exists() and (out / "recording.rrd").exists()
    (out / "notes.txt").write_text("mine")
    args = ["--quiet", "experiment", _kinetic_table(tmp_path), "--out", str(out), "--overwrite", "--no-record"]
    assert main(args) == 0
    assert sorted(p.name for p in out.glob("trajectory_*")) == [
        "trajectory_kinetic.csv",
        "trajectory_kinetic.npz",
        "trajectory_kinetic_executable.csv",
        "trajectory_kinetic_executable.npz",
    ]
    assert not (out / "recording.rrd").exists()
    assert (out / "notes.txt").read_text() == "mine"  # files the runs do not write stay
    assert set(json.loads((out / "scores.json").read_text())["variants"]) == {"kinetic"}


def test_an_interrupted_overwrite_leaves_the_earlier_run_as_it_was(tmp_path, monkeypatch, capsys):
    """The run is staged in a hidden directory and renamed into place only when complete: an
    interruption while recording (after every other file was written) changes no file of the
    earlier run and leaves no staging directory; a staging directory left by a killed
    process is removed by the next --overwrite run."""
    import geodesic_transfer.pipeline.outputs as outputs
    from geodesic_transfer.pipeline.outputs import STAGING_PREFIX

    out = tmp_path / "run"
    assert main(["--quiet", "experiment", _kinetic_table(tmp_path, ("kinetic", "again")), "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert {"config.yaml", "scores.json", "joints.png", "recording.rrd", "trajectory_again.csv"} <= set(before)

    def killed(result, out_dir, **kwargs):
        assert (out_dir / "scores.json").exists() and out_dir.name.startswith(STAGING_PREFIX)
        raise KeyboardInterrupt

    monkeypatch.setattr(outputs, "record_experiment", killed)
    assert main(["--quiet", "experiment", _kinetic_table(tmp_path), "--out", str(out), "--overwrite"]) == 130
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    monkeypatch.undo()
    (out / f"{STAGING_PREFIX}killed").mkdir()
    (out / f"{STAGING_PREFIX}killed" / "scores.json").write_text("{")
    fresh = tmp_path / "fresh"
    (fresh / f"{STAGING_PREFIX}killed").mkdir(parents=True)
    assert main(["--quiet", "experiment", _kinetic_table(tmp_path), "--out", str(fresh)]) == 2
    assert "only the staging directory of an interrupted run" in capsys.readouterr().err
    assert main(["--quiet", "experiment", _kinetic_table(tmp_path), "--out", str(out), "--overwrite"]) == 0
    assert not list(out.glob(f"{STAGING_PREFIX}*"))
    assert set(json.loads((out / "scores.json").read_text())["variants"]) == {"kinetic"}
    assert (
        not (out / "trajectory_again.npz").exists() and (out / "recording.rrd").read_bytes() != before["recording.rrd"]
    )


def test_publishing_removes_the_old_scores_first_and_a_failed_recording_keeps_the_run(tmp_path, monkeypatch):
    """An interruption while the staged files are renamed into place leaves no scores.json
    (the old one is removed first, the new one renamed in last), so a mixed directory is
    visibly incomplete; a recording that fails with an error keeps the rest of the run, as
    before staging; --overwrite of a parent directory removes a staging leftover there."""
    import os
    from pathlib import Path

    import geodesic_transfer.pipeline.outputs as outputs

    out = tmp_path / "run"
    assert main(["--quiet", "experiment", _kinetic_table(tmp_path, ("kinetic", "old")), "--out", str(out)]) == 0
    replace, renamed = os.replace, []

    def interrupted(src, dst):  # the fourth rename into the run directory is interrupted
        if Path(dst).parent == out:
            if len(renamed) == 3:
                raise KeyboardInterrupt
            renamed.append(dst)
        replace(src, dst)

    monkeypatch.setattr(outputs.os, "replace", interrupted)
    args = ["--quiet", "experiment", _kinetic_table(tmp_path), "--out", str(out), "--overwrite", "--no-record"]
    assert main(args) == 130  # interrupted
    monkeypatch.undo()
    assert renamed and not (out / "scores.json").exists()

    def failing(result, out_dir, **kwargs):
        raise RuntimeError("recorder failed")

    fresh = tmp_path / "fresh"
    monkeypatch.setattr(outputs, "record_experiment", failing)
    with pytest.raises(RuntimeError, match="recorder failed"):
        main(["--quiet", "experiment", _kinetic_table(tmp_path), "--out", str(fresh)])
    monkeypatch.undo()
    assert {"scores.json", "config.yaml", "trajectory_kinetic.npz", "joints.png"} <= {p.name for p in fresh.iterdir()}
    assert not list(fresh.glob(".staging-*"))
    top = tmp_path / "top"
    (top / ".staging-killed").mkdir(parents=True)
    outputs.prepare_output_dir(top, overwrite=True)
    assert not (top / ".staging-killed").exists()


def test_bad_output_paths_and_transfer_configs_are_refused_before_any_work(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    code = main(["--quiet", "experiment", _kinetic_table(tmp_path), "--out", str(tmp_path / "file" / "sub")])
    err = capsys.readouterr().err
    assert code == 2 and "lies under" in err and "which is a file, not a directory" in err
    motion = tmp_path / "m.xml"
    motion.write_text("<MMM/>")
    for text, message in (
        ("", "is empty (no YAML content)"),
        ("- 1\n- 2\n", "a transfer config is a mapping"),
        ("scene: [1]\n", "'scene' must be a mapping, got list"),
    ):
        (tmp_path / "t.yaml").write_text(text)
        args = ["transfer", str(motion), "--config", str(tmp_path / "t.yaml"), "--out", str(tmp_path / "o")]
        assert main(args) == 2
        assert message in capsys.readouterr().err
    (tmp_path / "t.yaml").write_text("variants: null\n")
    args = [
        "transfer",
        str(motion),
        "--config",
        str(tmp_path / "t.yaml"),
        "--variants",
        "inv",
        "--out",
        str(tmp_path / "o"),
    ]
    assert (
        main(args) == 2 and "the config defines none, and collision_ik is always available" in capsys.readouterr().err
    )
    assert not (tmp_path / "o").exists()


def test_transfer_offers_the_collision_ik_baseline_without_a_config(tmp_path, capsys):
    """``--variants`` takes collision_ik although the shipped transfer config does not define it; the
    written config.yaml records it, so the run reproduces."""
    out = tmp_path / "o"
    args = ["--quiet", "transfer", SYNTHETIC, "--variants", "collision_ik", "--no-record"]
    assert main([*args, "--out", str(out)]) == 0
    scores = json.loads((out / "scores.json").read_text())["variants"]
    assert set(scores) == {"collision_ik"} and scores["collision_ik"]["geodesics"] == 0
    assert scores["collision_ik"]["keypose_error_m"] < 0.05 and not scores["collision_ik"]["certified"]
    written = yaml.safe_load((out / "config.yaml").read_text())["variants"]
    assert set(written) == {"collision_ik"} and written["collision_ik"]["metric"] == "collision_ik"
    assert (out / "trajectory_collision_ik.npz").is_file()
    # a continuation needs its source among the picked variants, which run in the config's order
    continued = {"inv": {"barrier": "inv"}, "c": {"barrier": "compact", "d0": 0.2, "initial_guess": "inv"}}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump({"variants": continued}, sort_keys=False))
    args = ["transfer", SYNTHETIC, "--config", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "c")]
    assert main([*args, "--variants", "c"]) == 2
    assert "'c' continues from 'inv' (its initial_guess); add it: --variants inv,c." in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


def test_robot_section_errors_name_the_section(tmp_path, capsys):
    raw = yaml.safe_load(open(_kinetic_table(tmp_path)))
    raw["robot"]["limits"] = {"bogus": [0.0, 1.0]}
    (tmp_path / "r.yaml").write_text(yaml.safe_dump(raw))
    assert main(["--quiet", "experiment", str(tmp_path / "r.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "error: robot.limits: limits given for 'bogus'" in capsys.readouterr().err
    raw["robot"] = {"name": "armar6", "arm": "right", "other_arm": [0.0, 0.0]}
    (tmp_path / "r.yaml").write_text(yaml.safe_dump(raw))
    assert main(["--quiet", "experiment", str(tmp_path / "r.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "error: robot.other_arm: 2 values given; the left arm has 8 joints" in capsys.readouterr().err


def test_panda_self_collisions_are_not_measured(tmp_path):
    """A robot without a collision model: self_collision_pct is null (nothing was measured),
    not 0."""
    raw = {
        "name": "panda_line",
        "robot": {"name": "panda", "arm": "arm"},
        "scene": {
            "start": {"joints": [0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.5]},
            "goal": {"joints": [0.5, 0.0, 0.3, -1.5, 0.2, 1.8, 0.9]},
        },
        "variants": {"kinetic": {"metric": "kinetic"}},
        "evaluation": {"mesh_check": False},
    }
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(raw))
    assert main(["--quiet", "experiment", str(tmp_path / "p.yaml"), "--out", str(tmp_path / "o"), "--no-record"]) == 0
    scores = json.loads((tmp_path / "o" / "scores.json").read_text())["variants"]["kinetic"]
    assert scores["self_collision_pct"] is None and scores["obstacle_collision_pct"] == 0.0


def test_written_config_records_the_data_directory(tmp_path, shared_data):
    """A motion run with --data-dir: the written config.yaml names that directory, so running
    it again (without --data-dir, from elsewhere) reads the same file and gives the same
    scores."""
    raw = {
        "name": "h2m_short",
        "scene": {"motion": {"file": "kit/hand_to_mouth_right_arm_01.xml", "end_frame": 120}},
        "variants": {"kinetic": {"metric": "kinetic"}},
        "evaluation": {"mesh_check": False},
    }
    (tmp_path / "h.yaml").write_text(yaml.safe_dump(raw))
    first, again = tmp_path / "first", tmp_path / "again"
    args = ["--quiet", "experiment", str(tmp_path / "h.yaml"), "--out", str(first), "--no-record"]
    assert main([*args, "--data-dir", str(shared_data)]) == 0
    written = yaml.safe_load((first / "config.yaml").read_text())
    assert written["data_dir"] == str(shared_data.resolve())
    assert main(["--quiet", "experiment", str(first / "config.yaml"), "--out", str(again), "--no-record"]) == 0
    scores = [json.loads((d / "scores.json").read_text())["variants"]["kinetic"] for d in (first, again)]
    assert scores[0]["length_kinetic"] == scores[1]["length_kinetic"] and scores[0]["geodesics"] >= 1


def test_reproduce_prints_skipped_experiments_even_when_quiet(tmp_path, capsys):
    """--quiet means "print only errors": an experiment skipped for bad input is one."""
    from geodesic_transfer.config.loading import load_experiment
    from geodesic_transfer.pipeline.reproduce import run_many

    config = load_experiment(
        {"name": "gone", "scene": {"motion": {"file": "kit/nope.xml"}}, "variants": {"kinetic": {"metric": "kinetic"}}},
        data_dir=tmp_path,
    )
    code = run_many({"gone": config}, tmp_path / "out", log=lambda message: None, record=False)
    assert code == 2
    err = capsys.readouterr().err
    assert "error: [1/1] gone skipped: scene.motion.file: 'kit/nope.xml' not found" in err


@pytest.mark.filterwarnings("ignore::geodesic_transfer.retarget.ik.ReachabilityWarning")
def test_the_velocity_ratio_counts_each_geodesics_start_velocity(shared_data, tmp_path):
    """A transfer of several geodesics: at each boundary the velocity jumps (each geodesic is
    timed on its own). The npz records the next segment's start velocity beside qd, and the
    run files alone give the velocity ratio; on wave_left01 the start velocities raise it."""
    out = tmp_path / "wave"
    motion = str(shared_data / "kit" / "wave_left01.xml")
    args = ["--quiet", "transfer", motion, "--arm", "left", "--variants", "kinetic", "--no-record", "--out", str(out)]
    assert main(args) == 0
    variant = json.loads((out / "scores.json").read_text())["variants"]["kinetic"]
    trajectory = np.load(out / "trajectory_kinetic.npz")
    assert variant["geodesics"] > 2
    assert trajectory["segment_start_qd"].shape == (variant["geodesics"] - 1, 8)
    index = trajectory["segment_start_index"]
    assert (np.diff(index) > 0).all() and 0 < index[0] and index[-1] < len(trajectory["times"]) - 1
    limits = load_robot("armar6", "left").velocity_limits.numpy()
    every = np.concatenate([trajectory["qd"], trajectory["segment_start_qd"]])
    assert np.abs(every / limits).max() == pytest.approx(variant["velocity_limit_ratio"], abs=1e-4)
    jumps = np.abs(trajectory["segment_start_qd"] - trajectory["qd"][index]).max()
    assert jumps > 0.1  # rad/s: the boundary sample's qd is the previous segment's end velocity


def test_key_poses_moved_out_of_collision_warn_about_their_hand_error(shared_data):
    """wave_left01's key poses near the torso are moved out of self-collision at a hand cost
    of up to 46 mm; each such key is named with its error (it used to be silent)."""
    from geodesic_transfer.config.loading import load_shipped_experiment
    from geodesic_transfer.pipeline.experiment import prepare_scene
    from geodesic_transfer.retarget.ik import ReachabilityWarning

    config = load_shipped_experiment("waving_short", mesh_check=False, data_dir=shared_data)
    with pytest.warns(ReachabilityWarning, match=r"moved out of collision now miss their hand target") as caught:
        scene = prepare_scene(config, log=lambda message: None)
    message = str(next(w.message for w in caught if "now miss their hand target" in str(w.message)))
    errors = [float(value) for value in re.findall(r"\d+: ([\d.]+) mm", message)]
    hands = scene.arm.link_pose(scene.keys.q)[:, :3, 3]
    measured = 1e3 * (hands - scene.keys.hand_targets).norm(dim=-1)
    assert max(errors) == pytest.approx(float(measured.max()), abs=0.06) and min(errors) > 5.0


def test_the_held_other_arm_is_drawn_where_the_collision_model_puts_it():
    """arms_crossing holds the left hand at about (0.45, -0.05, 0.95) m in the world: the
    recording's and render_run's link poses place it there (they used the frozen rest pose)."""
    from geodesic_transfer.collision.obstacles import base_from_world
    from geodesic_transfer.collision.other_arm import link_transforms_with_other_arm, other_arm
    from geodesic_transfer.config.loading import load_shipped_experiment
    from geodesic_transfer.pipeline.experiment import build_arm

    config = load_shipped_experiment("arms_crossing", mesh_check=False)
    arm = build_arm(config)
    q = torch.tensor([config.scene.start.joints], dtype=torch.float64)
    T = link_transforms_with_other_arm(arm, q, config.robot.other_arm)
    left = other_arm(arm)
    expected = left.link_pose(torch.tensor([config.robot.other_arm], dtype=torch.float64), "hand_fixed_r0")
    assert torch.allclose(T[0, arm.link_index("hand_fixed_r0")], expected[0], atol=1e-12)
    world = torch.linalg.inv(base_from_world(arm)) @ T[0, arm.link_index("hand_fixed_r0")]
    assert torch.allclose(world[:3, 3], torch.tensor([0.45, -0.05, 0.95], dtype=torch.float64), atol=0.01)
    assert torch.equal(
        T[0, arm.link_index("hand_fixed_r1")], arm.link_transforms(q)[0, arm.link_index("hand_fixed_r1")]
    )


@pytest.mark.slow
def test_the_readme_demo_command_runs_and_reports(tmp_path):
    """`geodesic-transfer demo --out DIR` (the README's first command, on its embedded
    default): exit 0, one folder per scene, and a report whose table rows match the scores."""
    out = tmp_path / "demo"
    assert main(["--quiet", "demo", "--out", str(out), "--no-record"]) == 0
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["arms_crossing", "table", "transfer_synthetic_reach"]
    report = (out / "report.md").read_text()
    assert "## Table I" in report and "## Table II" in report
    assert "a transfer of the project's SYNTHETIC clip `synthetic_reach.xml`, which has no paper numbers" in report
    table = json.loads((out / "table" / "scores.json").read_text())["variants"]
    assert table["inv"]["certified"] and table["inv"]["obstacle_collision_pct"] == 0.0
    row = next(line for line in report.splitlines() if line.startswith("| table |") and "(64.00)" in line)
    assert f"{table['kinetic']['obstacle_collision_pct']:.2f} (64.00)" in row


@pytest.mark.slow
def test_the_recording_shows_every_collision_body_and_one_time_point_per_step(table_run):
    """The boxes of the collision model (platform, torso, clavicles, neck) are drawn with the
    capsules, on every variant; robot and metric samples share the 201 time points of the
    2 s scene at 100 Hz (times rounded to whole nanoseconds, not truncated)."""
    from geodesic_transfer.visualization.replay import read_recording

    _, out = table_run
    summary = read_recording(out / "recording.rrd")
    for variant in ("kinetic", "inv"):
        for link in ("platform", "torso", "arm_cla_r1", "lower_neck"):
            assert f"robot/{variant}/links/{link}/boxes" in summary.entities, (variant, link)
    assert summary.timelines["motion_time"].num_steps == 201
