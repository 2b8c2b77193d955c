"""Bad input to the command line is refused before any work, with what was wrong and how to
fix it; an interrupted run leaves nothing half-done; a directory holds one run only."""

import json
import warnings
from pathlib import Path

import pytest

from geodesic_transfer import cli
from geodesic_transfer.cli import main
from geodesic_transfer.config.data_dir import motion_file
from geodesic_transfer.errors import EXIT_BAD_INPUT, EXIT_INTERRUPTED
from geodesic_transfer.resources import CONFIG_DIR, DATA_DIR, SYNTHETIC_CLIP

SYNTHETIC = str(SYNTHETIC_CLIP)


def _no_work(monkeypatch):
    """Fail the test if any experiment starts solving."""

    def refuse(*args, **kwargs):
        raise AssertionError("work started before the input was refused")

    monkeypatch.setattr("geodesic_transfer.pipeline.experiment.run_experiment", refuse)
    monkeypatch.setattr("geodesic_transfer.pipeline.reproduce.run_experiment", refuse)
    monkeypatch.setattr("geodesic_transfer.benchmarks.suite.run_suite", refuse)


def test_a_motion_argument_resolves_against_the_data_directory(tmp_path, capsys, monkeypatch):
    _no_work(monkeypatch)
    args = ["--quiet", "transfer", "kit/nope.xml", "--data-dir", str(tmp_path), "--out", str(tmp_path / "o")]
    assert main(args) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"motion file 'kit/nope.xml' not found (searched kit/nope.xml and {tmp_path}/kit/nope.xml" in err
    assert f"data directory {tmp_path})" in err and "--data-dir" in err
    assert motion_file("synthetic_reach.xml", DATA_DIR) == DATA_DIR / "synthetic_reach.xml"
    assert motion_file(SYNTHETIC, tmp_path) == Path(SYNTHETIC)  # as given first
    (tmp_path / "synthetic_reach.xml").write_text("")
    assert motion_file("synthetic_reach.xml", tmp_path) == tmp_path / "synthetic_reach.xml"  # the data dir's first
    (tmp_path / "kit").mkdir()
    with pytest.raises(Exception, match="motion 'kit' is a directory; give an MMM .xml file"):
        motion_file("kit", tmp_path)


@pytest.mark.parametrize(
    "args, message",
    [
        (["transfer", SYNTHETIC, "--variants", ""], "--variants: '' names no variant"),
        (["transfer", SYNTHETIC, "--variants", " , "], "--variants: ' , ' names no variant"),
        (["transfer", SYNTHETIC, "--tolerance", "-1"], "--tolerance: must be a finite number > 0"),
        (["reproduce", "--only", ""], "--only: '' names no experiment"),
    ],
)
def test_empty_or_impossible_flags_are_refused(tmp_path, capsys, monkeypatch, args, message):
    _no_work(monkeypatch)
    assert main(["--quiet", *args, "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_benchmark_output_is_checked_before_the_suite_runs(tmp_path, capsys, monkeypatch):
    _no_work(monkeypatch)
    existing = tmp_path / "bench.json"
    existing.write_text("{}")
    assert main(["benchmark", "--out", str(existing)]) == EXIT_BAD_INPUT
    assert "exists; pass --overwrite to replace it" in capsys.readouterr().err
    assert main(["benchmark", "--out", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "is a directory; give a file name" in capsys.readouterr().err
    assert existing.read_text() == "{}"


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs /proc (Linux)")
def test_an_unwritable_output_directory_is_refused_before_solving(capsys, monkeypatch):
    """Permission bits say nothing for root or for /proc: the check tries to write."""
    _no_work(monkeypatch)
    assert main(["--quiet", "experiment", "table", "--out", "/proc/geodesic_transfer_out"]) == 2
    assert "cannot write into '/proc'" in capsys.readouterr().err


def test_an_interrupt_is_one_line_and_leaves_no_directory(tmp_path, capsys, monkeypatch):
    from geodesic_transfer.pipeline import outputs

    def interrupted(result, out_dir):
        (out_dir / "scores.json").write_text("half")  # into the staging directory
        raise KeyboardInterrupt

    monkeypatch.setattr(outputs, "write_outputs", interrupted)
    out = tmp_path / "first"
    with pytest.raises(KeyboardInterrupt):
        outputs.write_run(object(), out)
    assert not out.exists()  # created by the run, removed with its staging directory
    monkeypatch.setattr(cli, "_cmd_robots", lambda args: (_ for _ in ()).throw(KeyboardInterrupt()))
    assert main(["robots"]) == EXIT_INTERRUPTED
    err = capsys.readouterr().err
    assert err.startswith("interrupted:") and err.count("\n") == 1 and "Traceback" not in err


def test_warnings_are_one_line_quiet_hides_them_and_nothing_leaks(capsys, monkeypatch):
    """A warning during a command is one line on stderr, none under -q; after main() returns
    (it may be called from Python) the process's warning settings are as before."""

    def warns(args):
        warnings.warn("key pose 0 is out of reach", UserWarning, stacklevel=1)
        return 0

    monkeypatch.setattr(cli, "_cmd_robots", warns)
    before = (warnings.showwarning, list(warnings.filters))
    assert main(["robots"]) == 0
    assert capsys.readouterr().err == "warning: key pose 0 is out of reach\n"
    assert main(["-q", "robots"]) == 0
    assert capsys.readouterr().err == ""
    assert (warnings.showwarning, list(warnings.filters)) == before


def test_switching_to_both_arms_keeps_the_earlier_run_until_both_are_written(tmp_path, monkeypatch):
    """`--arm both --overwrite` over a single run removes that run only after both arms are
    written: interrupted while writing, the directory still holds the earlier run whole."""
    from geodesic_transfer.pipeline import outputs

    out = tmp_path / "run"
    out.mkdir()
    earlier = {"scores.json": "{}", "config.yaml": "name: t\n", "trajectory_kinetic.npz": "x", "notes.txt": "mine"}
    for name, text in earlier.items():
        (out / name).write_text(text)
    monkeypatch.setattr("geodesic_transfer.pipeline.experiment.run_experiment", lambda config, **kw: object())

    def interrupted(result, out_dir, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(outputs, "write_run", interrupted)
    args = ["--quiet", "transfer", SYNTHETIC, "--arm", "both", "--sequential", "--out", str(out), "--overwrite"]
    assert main(args) == EXIT_INTERRUPTED
    assert {p.name: p.read_text() for p in out.iterdir()} == earlier
    outputs.remove_run_files(out)  # what follows the two arms: the run's files, not the user's
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_a_single_run_removes_only_a_two_arm_runs_files(tmp_path):
    """Without a two_arms.json, right/ and left/ are not an earlier --arm both run and stay;
    with one, only the run files in them go, and a user's file keeps its directory."""
    from geodesic_transfer.pipeline import outputs

    out = tmp_path / "out"
    for side in ("right", "left"):
        (out / side).mkdir(parents=True)
        (out / side / "scores.json").write_text("{}")
        (out / side / "trajectory_inv.csv").write_text("t")
    (out / "left" / "mine").mkdir()
    (out / "left" / "mine" / "data.txt").write_text("keep")
    outputs.remove_two_arm_run(out)
    assert (out / "right" / "scores.json").exists() and (out / "left" / "mine" / "data.txt").exists()
    (out / "two_arms.json").write_text("{}")
    outputs.remove_two_arm_run(out)
    assert sorted(p.name for p in out.iterdir()) == ["left"]  # right/ held only run files
    assert [p.name for p in (out / "left").iterdir()] == ["mine"]


def test_an_interrupted_first_run_removes_the_directories_it_created(tmp_path, monkeypatch):
    from geodesic_transfer.pipeline import outputs

    def interrupted(result, out_dir):
        raise KeyboardInterrupt

    monkeypatch.setattr(outputs, "write_outputs", interrupted)
    (tmp_path / "kept").mkdir()
    with pytest.raises(KeyboardInterrupt):
        outputs.write_run(object(), tmp_path / "kept" / "a" / "b")
    assert [p.name for p in tmp_path.iterdir()] == ["kept"] and not any((tmp_path / "kept").iterdir())


def test_assumed_limits_are_the_continuous_joints_not_configured():
    from geodesic_transfer.pipeline.outputs import assumed_limits
    from geodesic_transfer.robot.registry import load_robot

    arm = load_robot("armar6", "right")
    continuous = [n for n, k in zip(arm.joint_names, arm.joint_types, strict=True) if k == "continuous"]
    assert [n.split("_")[1] for n in continuous] == ["t23", "t45", "t67"]
    flags = assumed_limits(arm, {continuous[0]: [-1.0, 1.0]})
    assert [n for n, f in zip(arm.joint_names, flags, strict=True) if f] == continuous[1:]


@pytest.mark.slow
def test_a_directory_holds_one_run_after_switching_between_one_and_both_arms(tmp_path):
    out = tmp_path / "mix"
    single = ["--quiet", "transfer", SYNTHETIC, "--variants", "kinetic", "--no-record", "--out"]
    assert main([*single, str(out)]) == 0
    assert main([*single, str(out), "--arm", "both", "--overwrite"]) == 0
    joint = ["joint_trajectory_kinetic.csv", "joint_trajectory_kinetic.npz"]
    assert sorted(p.name for p in out.iterdir()) == [*joint, "left", "right", "two_arms.json"]  # no single run's
    assert json.loads((out / "right" / "scores.json").read_text())["variants"]["kinetic"]
    assert main([*single, str(out), "--overwrite"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert "two_arms.json" not in names and "right" not in names and "left" not in names
    assert not set(joint) & set(names)
    assert {"scores.json", "config.yaml", "trajectory_kinetic.npz"} <= set(names)


def test_bad_motions_are_reported_before_the_first_solve(tmp_path, capsys, monkeypatch):
    """``reproduce`` checks every experiment's motion file before solving any (it used to
    report a missing one only when its turn came); ``demo`` refuses a motion that is not MMM
    XML before its two scenes run."""
    from geodesic_transfer.config.loading import load_experiment
    from geodesic_transfer.pipeline.reproduce import run_many

    def solving(config, **kwargs):
        err = capsys.readouterr().err
        assert "error: [2/2] gone skipped: scene.motion.file: 'kit/nope.xml' not found" in err
        raise AssertionError("reported first")  # enough: the table would be solved now

    monkeypatch.setattr("geodesic_transfer.pipeline.reproduce.run_experiment", solving)
    gone = load_experiment(
        {"name": "gone", "scene": {"motion": {"file": "kit/nope.xml"}}, "variants": {"kinetic": {"metric": "kinetic"}}},
        data_dir=tmp_path,
    )
    configs = {"table": load_experiment(CONFIG_DIR / "table.yaml"), "gone": gone}
    with pytest.raises(AssertionError, match="reported first"):
        run_many(configs, tmp_path / "out", log=lambda message: None, record=False)
    _no_work(monkeypatch)
    text = tmp_path / "notes.xml"
    text.write_text("not a motion\n")
    assert main(["--quiet", "demo", str(text), "--out", str(tmp_path / "demo")]) == EXIT_BAD_INPUT
    assert "notes.xml" in capsys.readouterr().err and not (tmp_path / "demo").exists()


def test_an_interrupted_reproduce_leaves_no_empty_directory(tmp_path, monkeypatch):
    from geodesic_transfer.config.loading import load_experiment
    from geodesic_transfer.pipeline.reproduce import run_many

    def interrupted(config, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("geodesic_transfer.pipeline.reproduce.run_experiment", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_many({"table": load_experiment(CONFIG_DIR / "table.yaml")}, tmp_path / "a" / "b", log=lambda m: None)
    assert not (tmp_path / "a").exists()
