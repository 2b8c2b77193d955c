"""replay(): resolves run directories, rejects bad files with clear messages, summarises
headless and starts the viewer when there is a display."""

from __future__ import annotations

import os
import re
import stat
import sys
from pathlib import Path

import pytest
import rerun as rr

from geodesic_transfer.errors import RecordingError
from geodesic_transfer.visualization import replay as replay_module
from geodesic_transfer.visualization.replay import main, read_header, replay
from tests.visualization import T_STEPS, write_synthetic_recording


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run")
    write_synthetic_recording(out)
    return out


@pytest.fixture
def no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


def test_missing_file(tmp_path):
    with pytest.raises(RecordingError, match=r"no recording found: '.*nope\.rrd' does not exist"):
        replay(tmp_path / "nope.rrd")


def test_directory_without_recording(tmp_path):
    with pytest.raises(RecordingError, match=r"recording\.rrd' does not exist. Runs write it unless --no-record"):
        replay(tmp_path)
    # a demo or `transfer --arm both` directory: its runs are named
    for side in ("right", "left"):
        (tmp_path / side).mkdir()
        (tmp_path / side / "recording.rrd").write_bytes(b"")
    with pytest.raises(RecordingError, match=r"Its sub-directories hold runs; pass one of: .*left, .*right\."):
        replay(tmp_path)


def test_text_file_is_not_a_rerun_recording(tmp_path):
    path = tmp_path / "x.rrd"
    path.write_text("just some text\n")
    with pytest.raises(RecordingError, match=r"x\.rrd' is not a Rerun recording: .*'RRF2'"):
        replay(path)


def test_empty_file_is_not_a_rerun_recording(tmp_path):
    path = tmp_path / "x.rrd"
    path.write_bytes(b"")
    with pytest.raises(RecordingError, match="not a Rerun recording: the file is empty"):
        replay(path)


def test_incompatible_version_names_both_versions(run_dir, tmp_path):
    data = (run_dir / "recording.rrd").read_bytes()
    old = tmp_path / "old.rrd"
    old.write_bytes(data[:4] + bytes([0, 9, 0, 0]) + data[8:])  # header says Rerun 0.9.0
    assert read_header(old) == (b"RRF2", "0.9.0")
    with pytest.raises(RecordingError) as info:
        replay(old, spawn_viewer=False)
    message = str(info.value)
    assert "written by Rerun 0.9.0" in message and "incompatible" in message
    assert f"installed rerun-sdk {rr.__version__}" in message


def test_truncated_file(run_dir, tmp_path):
    data = (run_dir / "recording.rrd").read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError, match="truncated or corrupt"):
        replay(cut, spawn_viewer=False)


def test_headless_summary(run_dir, no_display, capsys):
    assert replay(run_dir) == 0
    out = capsys.readouterr().out
    first = out.splitlines()[0]
    assert first.startswith("no display") and "not starting the Rerun viewer" in first
    assert f"written by Rerun {rr.__version__}" in out
    assert f"motion_time  duration  0.000 s .. {(T_STEPS - 1) * 0.1:.3f} s  ({T_STEPS} steps)" in out
    assert "iteration    sequence  0 .. 19  (20 steps)" in out
    assert "variants (2): baseline, ours" in out
    assert "/robot/ours/links/forearm" not in out  # one line per group; --full lists each entity
    assert re.search(r"\n  /robot +\d+ entities; per variant \(2\); motion_time: up to 50 frames", out)
    assert re.search(r"\n  /solver +\d+ entities; per variant \(2\); iteration: up to 20 frames", out)
    path = run_dir / "recording.rrd"
    assert out.endswith(
        "to view it:\n"
        f"  rerun {path}    (the desktop viewer of pip install rerun-sdk=={rr.__version__})\n"
        f"  rerun --web-viewer {path}    (in a browser)\n"
        "  or copy the .rrd file to a machine with a display and open it there\n"
    )
    assert len(out.splitlines()) <= 30


def test_full_summary_lists_every_entity(run_dir, no_display, capsys):
    assert replay(run_dir, full=True) == 0
    out = capsys.readouterr().out
    assert "/robot/ours/links/forearm" in out and "motion_time: 50 frames" in out
    assert "/solver/baseline/energy" in out and "iteration: 20 frames [0 .. 19]" in out
    assert "/human/skeleton" in out and "/scores" in out


def test_the_cli_summary_of_a_real_run_is_short(tmp_path, capsys):
    """A transfer's recording (over 200 entities) summarised in at most 30 lines."""
    from geodesic_transfer.cli import main

    args = ["-q", "transfer", "synthetic_reach.xml", "--variants", "kinetic,exp", "--out", str(tmp_path)]
    assert main(args) == 0
    capsys.readouterr()
    assert main(["replay", str(tmp_path), "--summary"]) == 0
    short = capsys.readouterr().out
    assert main(["replay", str(tmp_path), "--summary", "--full"]) == 0
    full = capsys.readouterr().out
    assert len(short.splitlines()) <= 30 < len(full.splitlines())
    assert f"rerun --web-viewer {tmp_path / 'recording.rrd'}" in short


def test_summary_only_accepts_the_file_itself(run_dir, capsys):
    assert replay(run_dir / "recording.rrd", spawn_viewer=False) == 0
    out = capsys.readouterr().out
    assert not out.startswith("no display") and "variants (2)" in out


def _fake_viewer(tmp_path: Path, code: int) -> Path:
    log = tmp_path / "viewer_args.txt"
    script = tmp_path / "fake_rerun"
    script.write_text(f'#!/bin/sh\necho "$@" > "{log}"\nexit {code}\n')
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return script


@pytest.mark.skipif(os.name != "posix", reason="shell script as a fake viewer")
def test_display_spawns_the_viewer(run_dir, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(replay_module, "viewer_binary", lambda: str(_fake_viewer(tmp_path, 0)))
    assert replay(run_dir, wait=True) == 0
    assert (tmp_path / "viewer_args.txt").read_text().strip() == str(run_dir / "recording.rrd")
    assert "variants" not in capsys.readouterr().out  # no summary when the viewer runs


@pytest.mark.skipif(os.name != "posix", reason="shell script as a fake viewer")
def test_failing_viewer_returns_its_code_and_prints_the_summary(run_dir, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")
    monkeypatch.setattr(replay_module, "viewer_binary", lambda: str(_fake_viewer(tmp_path, 3)))
    assert replay(run_dir) == 3
    out = capsys.readouterr().out
    assert "viewer exited with code 3" in out and "variants (2)" in out


def test_main_reports_errors_with_exit_code_2(tmp_path, capsys):
    assert main([str(tmp_path / "nope.rrd")]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.skipif(not (Path(sys.executable).parent / "rerun").exists(), reason="no rerun binary in this venv")
def test_viewer_binary_is_the_venv_one():
    assert replay_module.viewer_binary() == str(Path(sys.executable).parent / "rerun")
