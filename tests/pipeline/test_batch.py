"""`geodesic-transfer batch` on a real local Ray: each motion's directory is a `transfer` run
of it, a malformed file fails alone, a rerun skips, Ctrl-C resumes, and the summaries hold
the runs' scores."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from geodesic_transfer.cli import main
from geodesic_transfer.errors import EXIT_INTERRUPTED, EXIT_OK
from geodesic_transfer.pipeline.batch import EXIT_SOME_FAILED, MANIFEST, Job, expected_work, read_manifest
from geodesic_transfer.pipeline.batch_inputs import BatchItem
from geodesic_transfer.resources import SYNTHETIC_CLIP

REPO_ROOT = Path(__file__).resolve().parents[2]
MOTIONS = ("hand_to_mouth_right_arm_01", "take_book_from_shelf_right_arm_02")  # short KIT recordings
FAST = ["--variants", "kinetic", "--no-record"]  # the cheapest variant: M


def kit_subset(shared_data: Path, where: Path, names=MOTIONS, broken: bool = True) -> Path:
    """A directory of links to real KIT recordings, and a truncated (malformed) one."""
    where.mkdir(parents=True)
    for name in names:
        (where / f"{name}.xml").symlink_to(shared_data / "kit" / f"{name}.xml")
    if broken:
        (where / "broken.xml").write_bytes((shared_data / "kit" / "wave_left01.xml").read_bytes()[:5000])
    return where


def without_timings(scores: dict) -> dict:
    return {k: v for k, v in scores.items() if not k.endswith("seconds")}


@pytest.fixture(scope="module")
def batch_run(shared_data, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("batch")
    inputs = kit_subset(shared_data, tmp / "kit")
    out = tmp / "out"
    code = main(["--quiet", "batch", str(inputs), "--out", str(out), "--workers", "2", *FAST])
    return code, out, tmp


@pytest.mark.slow
@pytest.mark.realdata
def test_each_motion_is_a_transfer_run_and_the_malformed_one_fails_alone(batch_run):
    code, out, tmp = batch_run
    assert code == EXIT_SOME_FAILED
    records = read_manifest(out)
    assert sorted(records) == sorted([*MOTIONS, "broken"])
    broken = records["broken"]
    assert broken["status"] == "failed" and "\n" not in broken["error"]
    assert broken["error"].startswith("bad input:") and "malformed XML" in broken["error"]
    assert not (out / "broken").exists()
    for name in MOTIONS:
        assert records[name]["status"] == "done" and records[name]["error"] is None
        single = tmp / "single" / name
        assert main(["--quiet", "transfer", str(tmp / "kit" / f"{name}.xml"), "--out", str(single), *FAST]) == 0
        assert sorted(p.name for p in (out / name).iterdir()) == sorted(p.name for p in single.iterdir())
        assert (out / name / "config.yaml").read_text() == (single / "config.yaml").read_text()
        mine, theirs = (json.loads((d / "scores.json").read_text()) for d in (out / name, single))
        for variant, scores in theirs["variants"].items():
            got = without_timings(mine["variants"][variant])
            assert got.keys() == without_timings(scores).keys()
            for key, value in without_timings(scores).items():
                assert got[key] == pytest.approx(value, abs=1e-9, rel=0), key
            assert records[name]["scores"][variant]["length_kinetic"] == scores["length_kinetic"]
        a, b = (np.load(d / "trajectory_kinetic.npz") for d in (out / name, single))
        for key in ("times", "q", "qd", "segment_start_qd"):
            np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-9)
    # one worker process ran more than one motion (it keeps its loaded models between them)
    assert max(r["worker_motions"] for r in records.values()) >= 2
    assert {r["worker_niceness"] for r in records.values()} == {0}  # not Ray's default 15


@pytest.mark.slow
@pytest.mark.realdata
def test_the_summaries_hold_every_runs_scores_and_the_failure(batch_run):
    _, out, _ = batch_run
    with open(out / "summary.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert sorted((r["motion"], r["variant"], r["status"]) for r in rows) == sorted(
        [*((m, "kinetic", "done") for m in MOTIONS), ("broken", "", "failed")]
    )
    for row in rows:
        if row["status"] == "done":
            scores = json.loads((out / row["motion"] / "scores.json").read_text())["variants"]["kinetic"]
            assert float(row["joint_limit_violation_pct"]) == scores["joint_limit_violation_pct"]
            assert float(row["hand_path_deviation_m"]) == scores["hand_path_deviation_m"]
            assert float(row["length_ratio_M"]) == 1.0  # M against itself
    text = (out / "summary.md").read_text()
    violations = [json.loads((out / m / "scores.json").read_text())["variants"]["kinetic"] for m in MOTIONS]
    jl = [v["joint_limit_violation_pct"] for v in violations]
    assert f"| kinetic | 2 | no strict barrier | {np.mean(jl):.2f} / {max(jl):.2f} |" in text
    assert "| broken | bad input:" in text
    assert (out / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
@pytest.mark.realdata
def test_a_second_run_skips_everything_and_retries_the_failed_only_when_asked(batch_run, capfd):
    _, out, tmp = batch_run
    before = (out / MANIFEST).read_text()
    code = main(["batch", str(tmp / "kit"), "--out", str(out), "--workers", "2", *FAST])
    assert code == EXIT_SOME_FAILED  # the malformed file is still failed: retried only with --retry-failed
    assert "3 motion(s): 0 to run, 3 skipped" in capfd.readouterr().err
    assert (out / MANIFEST).read_text() == before
    old = read_manifest(out)
    assert main(["batch", str(tmp / "kit"), "--out", str(out), "--retry-failed", *FAST]) == EXIT_SOME_FAILED
    assert "3 motion(s): 1 to run, 2 skipped" in capfd.readouterr().err
    new = read_manifest(out)
    assert new["broken"]["finished_at"] >= old["broken"]["finished_at"] and new["broken"]["status"] == "failed"
    assert new["broken"]["worker_pid"] != old["broken"]["worker_pid"]  # run again, by a new Ray
    assert all(new[m] == old[m] for m in MOTIONS)


def _batch_process(args: list[str]) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO_ROOT), os.environ.get("PYTHONPATH", "")]))
    command = [sys.executable, "-m", "geodesic_transfer.cli", "batch", *args]
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.slow
@pytest.mark.realdata
def test_an_interrupted_batch_keeps_finished_motions_and_resumes(shared_data, tmp_path):
    names = (*MOTIONS, "walking_medium01_motion395")
    inputs = kit_subset(shared_data, tmp_path / "kit", names, broken=False)
    out = tmp_path / "out"
    args = [str(inputs), "--out", str(out), "--workers", "1", *FAST]
    process = _batch_process(args)
    deadline = time.monotonic() + 240
    while not read_manifest(out) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)
    assert process.poll() is None, process.communicate()
    process.send_signal(signal.SIGINT)  # Ctrl-C after the first motion finished
    _, err = process.communicate(timeout=120)
    assert process.returncode == EXIT_INTERRUPTED, err
    kept = read_manifest(out)
    assert kept and all(r["status"] == "done" for r in kept.values())
    for name in names:  # a motion's directory is whole or absent
        assert (out / name / "scores.json").is_file() == (name in kept), name
    assert not list(out.rglob(".staging-*"))
    process = _batch_process(args)
    _, err = process.communicate(timeout=300)
    assert process.returncode == EXIT_OK, err
    assert f"{len(names)} motion(s): {len(names) - len(kept)} to run, {len(kept)} skipped" in err
    resumed = read_manifest(out)
    assert sorted(resumed) == sorted(names) and all(r["status"] == "done" for r in resumed.values())
    assert all(resumed[m] == kept[m] for m in kept)  # not run again
    assert [json.loads(line)["motion"] for line in (out / MANIFEST).read_text().splitlines()] == sorted(names)
    assert yaml.safe_load((out / names[0] / "config.yaml").read_text())["scene"]["motion"]["arm"] == "right"


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::geodesic_transfer.retarget.ik.ReachabilityWarning")  # the idle left arm
def test_a_yaml_manifest_sets_each_motions_arm_and_directory(tmp_path):
    reach = SYNTHETIC_CLIP
    manifest = tmp_path / "motions.yaml"
    manifest.write_text(f"- {{file: {reach}, arm: both, out: reach/both}}\n- {{file: {reach}, out: reach/right}}\n")
    out = tmp_path / "out"
    assert main(["--quiet", "batch", str(manifest), "--out", str(out), "--workers", "2", *FAST]) == EXIT_OK
    records = read_manifest(out)
    assert {m: r["arm"] for m, r in records.items()} == {"reach/both": "both", "reach/right": "right"}
    assert (out / "reach" / "both" / "two_arms.json").is_file()
    assert sorted(records["reach/both"]["scores"]) == ["left/kinetic", "right/kinetic"]
    single = json.loads((out / "reach" / "right" / "scores.json").read_text())["variants"]["kinetic"]
    both_right = json.loads((out / "reach" / "both" / "right" / "scores.json").read_text())["variants"]["kinetic"]
    assert without_timings(both_right) == without_timings(single)  # the same arm, the same run
    with open(out / "summary.csv") as handle:
        runs = sorted((r["motion"], r["run"]) for r in csv.DictReader(handle))
    assert runs == [("reach/both", "left"), ("reach/both", "right"), ("reach/right", "")]


def _descendants(pid: int) -> dict[int, str]:
    """The live descendants of process ``pid``: {pid: command line} (from /proc)."""
    parents, commands = {}, {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parents[int(entry.name)] = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
                commands[int(entry.name)] = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except (OSError, IndexError, ValueError):
                continue
    found, frontier = {}, [pid]
    while frontier:
        parent = frontier.pop()
        for child, p in parents.items():
            if p == parent and child not in found:
                found[child] = commands[child]
                frontier.append(child)
    return found


@pytest.mark.slow
@pytest.mark.realdata
@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="finds the Ray worker in /proc (Linux)")
def test_a_killed_worker_fails_its_motion_only(shared_data, tmp_path):
    inputs = kit_subset(shared_data, tmp_path / "kit", broken=False)
    out = tmp_path / "out"
    process = _batch_process([str(inputs), "--out", str(out), "--workers", "1", *FAST])
    deadline, worker = time.monotonic() + 240, None
    while worker is None and time.monotonic() < deadline and process.poll() is None:
        running = [p for p, command in _descendants(process.pid).items() if command.startswith("ray::transfer_motion")]
        worker = running[0] if running else time.sleep(0.2)
    assert worker is not None, process.communicate()
    os.kill(worker, signal.SIGKILL)  # the worker this batch started, while it runs the first motion
    _, err = process.communicate(timeout=300)
    assert process.returncode == EXIT_SOME_FAILED, err
    records = read_manifest(out)
    crashed = [r for r in records.values() if r["status"] == "failed"]
    assert len(crashed) == 1 and crashed[0]["error"].startswith("worker crashed: ")
    assert not (out / crashed[0]["motion"]).exists()  # nothing half-written is left
    assert sum(r["status"] == "done" for r in records.values()) == 1  # the batch went on


def test_the_longest_motions_run_first(tmp_path):
    """Longest first: file size x runs x variants; an unreadable file counts as no work."""
    short, long = tmp_path / "short.xml", tmp_path / "long.xml"
    short.write_bytes(b"x" * 100)
    long.write_bytes(b"x" * 300)
    two = {"variants": {"kinetic": {}, "inv": {}}}

    def job(path, arm="right", base=two):
        return Job(BatchItem(path, path.stem), arm, base, "hash")

    assert expected_work(job(long)) == 600.0
    assert expected_work(job(short, arm="both")) == 400.0
    assert expected_work(job(short, base={"variants": {"kinetic": {}}})) == 100.0
    assert expected_work(job(tmp_path / "missing.xml")) == 0.0
    jobs = [job(short), job(long), job(short, arm="both")]
    assert [(j.item.out, j.arm) for j in sorted(jobs, key=expected_work, reverse=True)] == [
        ("long", "right"),
        ("short", "both"),
        ("short", "right"),
    ]
