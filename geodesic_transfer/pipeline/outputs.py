"""Write a run's files: resolved ``config.yaml``, ``scores.json``, one ``.npz`` and ``.csv``
trajectory per variant, the plots and the recording.

:func:`write_run` writes them all into a hidden staging directory inside the output
directory first and only then renames them into place, and removes an earlier run's files
that this run did not write. An interrupted run therefore leaves the directory as it was
(an earlier run's files stay whole and consistent with each other), not a mix of old and
new files; only an interruption during the final renames (milliseconds) can, and it leaves
no ``scores.json`` (removed first, renamed in last), so such a directory is visibly
incomplete. If the recording fails with an error, the rest of the run is kept with the
recorder's partial recording. A staging directory left by a killed process is removed by
the next ``--overwrite`` run (:func:`prepare_output_dir`).
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import torch

from geodesic_transfer.collision.other_arm import other_arm, other_arm_link_poses
from geodesic_transfer.config.strict import dump_yaml, to_plain
from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.evaluation.plots import plot_hand_paths, plot_joint_trajectories
from geodesic_transfer.files import write_atomic
from geodesic_transfer.pipeline.executable import EXECUTABLE_SUFFIX, geodesic_knots
from geodesic_transfer.pipeline.recording import record_experiment
from geodesic_transfer.timing.files import write_executable

STAGING_PREFIX = ".staging-"  # hidden directory in DIR that a run writes into first
TWO_ARMS_REPORT = "two_arms.json"  # `transfer --arm both`: DIR/right/, DIR/left/ and this
ARM_DIRECTORIES = ("right", "left")
TRAJECTORY_PREFIX = "trajectory_"  # DIR/trajectory_<variant>.npz and .csv
JOINT_TRAJECTORY_PREFIX = "joint_trajectory_"  # `transfer --arm both`: DIR/joint_trajectory_<variant>.csv, .npz


def prepare_output_dir(out_dir: Path, overwrite: bool, create: bool = True) -> Path:
    """Create ``out_dir`` (only check it with ``create=False``); refuse a non-empty one unless
    ``overwrite``."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigFileError(f"--out '{out_dir}' exists and is not a directory.")
    existing = next(p for p in (out_dir, *out_dir.parents) if p.exists() or p == Path(p.anchor))
    if not existing.is_dir():
        raise ConfigFileError(f"--out '{out_dir}' lies under '{existing}', which is a file, not a directory.")
    check_writable(existing, f"--out '{out_dir}'")
    if out_dir.exists() and any(out_dir.iterdir()) and not overwrite:
        if all(p.name.startswith(STAGING_PREFIX) for p in out_dir.iterdir()):
            raise ConfigFileError(
                f"output directory '{out_dir}' holds only the staging directory of an interrupted "
                "run; pass --overwrite to remove it or choose another --out."
            )
        raise ConfigFileError(
            f"output directory '{out_dir}' exists and is not empty; pass --overwrite to replace "
            "its files or choose another --out."
        )
    if overwrite and out_dir.is_dir():
        for leftover in out_dir.glob(f"{STAGING_PREFIX}*"):  # of a killed run
            shutil.rmtree(leftover, ignore_errors=True)
    if create:
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ConfigFileError(f"--out '{out_dir}': cannot create it ({error.strerror}).") from None
    return out_dir


def check_writable(directory: Path, what: str) -> None:
    """Refuse ``directory`` (an existing one) unless a file can be created in it: by trying,
    since permission bits alone say nothing for root or for file systems such as /proc."""
    try:
        probe = tempfile.mkdtemp(dir=directory, prefix=STAGING_PREFIX)
    except OSError as error:
        raise ConfigFileError(f"{what}: cannot write into '{directory}' ({error.strerror}).") from None
    os.rmdir(probe)


def write_run(result, out_dir: Path, *, overwrite: bool = False, record: bool = True) -> dict:
    """Create ``out_dir`` (refusing a non-empty one unless ``overwrite``), write every file of
    ``result`` and, with ``record``, its ``recording.rrd``; returns the scores."""
    created = created_directories(out_dir)
    out_dir = prepare_output_dir(out_dir, overwrite)
    stage = Path(tempfile.mkdtemp(dir=out_dir, prefix=STAGING_PREFIX))
    published = False
    try:
        scores = write_outputs(result, stage)
        if record:
            try:
                record_experiment(result, stage)
            except Exception:
                # the run itself is complete: keep it, with the recorder's aborted (valid,
                # partial) recording, as before staging; an interrupt discards everything
                _publish(stage, out_dir, result.variants, record)
                published = True
                raise
        _publish(stage, out_dir, result.variants, record)
        published = True
    finally:
        shutil.rmtree(stage, ignore_errors=True)
        if not published:
            remove_created(created)  # an interrupted first run leaves no empty directory behind
    return scores


def _publish(stage: Path, out_dir: Path, variants, record: bool) -> None:
    """Rename the staged files into ``out_dir`` (a replaced file keeps its mode) and remove
    the files of an earlier run that this run did not write (other variants' trajectories,
    a recording when not recording), so the directory describes one run only.

    An earlier ``scores.json`` is removed first and the new one renamed in last: a directory
    with a ``scores.json`` holds one whole run, also if these renames are interrupted."""
    scores = out_dir / "scores.json"
    if scores.exists():  # the new one keeps its mode
        os.chmod(stage / "scores.json", scores.stat().st_mode & 0o777)
        scores.unlink()
    written = {path.name for path in stage.iterdir()}
    for path in sorted(stage.iterdir()):
        if path.name != "scores.json":
            _replace_keeping_mode(path, out_dir / path.name)
    for path in trajectory_files(out_dir):  # of other variants, or of a timing not written now
        if path.name not in written:
            path.unlink()
    remove_two_arm_run(out_dir)  # of an earlier `transfer --arm both` into this directory
    if not record and (out_dir / "recording.rrd").exists():
        (out_dir / "recording.rrd").unlink()
    os.replace(stage / "scores.json", scores)


RUN_FILES = ("config.yaml", "joints.png", "hand_paths.png", "recording.rrd")  # besides scores.json


def remove_run_files(run_dir: Path) -> None:
    """Remove the files of the run in ``run_dir``, if it holds one (a ``scores.json``):
    ``scores.json`` first, so that an interruption leaves the directory visibly incomplete,
    then the other files a run writes, and nothing else (a user's files stay)."""
    scores = run_dir / "scores.json"
    if not scores.is_file():
        return
    scores.unlink()
    for path in [*(run_dir / n for n in RUN_FILES), *trajectory_files(run_dir)]:
        if path.is_file():
            path.unlink()


def trajectory_files(run_dir: Path) -> list[Path]:
    """The ``trajectory_<variant>.npz`` and ``.csv`` files of ``run_dir``."""
    return [p for p in run_dir.glob(f"{TRAJECTORY_PREFIX}*") if p.suffix in (".npz", ".csv")]


def remove_two_arm_run(out_dir: Path) -> None:
    """Remove an earlier ``transfer --arm both`` run in ``out_dir``: its ``two_arms.json``
    first, its joint trajectories (without it the arm directories are visibly not a pair), then the run files of
    ``right/`` and ``left/`` (each directory removed only if nothing else is in it). Without a
    ``two_arms.json`` there is no such run, and nothing is touched."""
    two_arms = out_dir / TWO_ARMS_REPORT
    if not two_arms.is_file():
        return
    two_arms.unlink()
    for path in out_dir.glob(f"{JOINT_TRAJECTORY_PREFIX}*"):
        if path.suffix in (".npz", ".csv"):
            path.unlink()
    for side in ARM_DIRECTORIES:
        if (out_dir / side / "scores.json").is_file():
            remove_run_files(out_dir / side)
            _remove_if_empty(out_dir / side)


def write_joint_trajectories(out_dir: Path, model, variants) -> None:
    """The joint trajectory of each variant of a joint two-arm transfer (VariantResults of the
    TwoArmModel ``model``): ``joint_trajectory_<variant>.csv`` (time_s and the 16 joints) and
    ``.npz`` (times, q, qd, joint_names, lower, upper)."""
    for name, v in variants.items():
        _write_trajectory(out_dir, f"{JOINT_TRAJECTORY_PREFIX}{name}", v, model)


def _write_trajectory(out_dir: Path, stem: str, v, arm, **extra) -> None:
    """``<stem>.npz`` (times, q, qd, joint_names, lower, upper and ``extra``) and ``<stem>.csv``
    (time_s and the joints) of the trajectory ``v`` of ``arm``'s joints."""
    buffer = io.BytesIO()
    np.savez(
        buffer,
        times=v.times.numpy(),
        q=v.q.numpy(),
        qd=v.qd.numpy(),
        joint_names=np.array(arm.joint_names),
        lower=arm.lower.numpy(),
        upper=arm.upper.numpy(),
        **extra,
    )
    write_atomic(out_dir / f"{stem}.npz", buffer.getvalue())
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(["time_s", *arm.joint_names])
    for t, row in zip(v.times.tolist(), v.q.tolist(), strict=True):
        writer.writerow([f"{t:.4f}", *(f"{x:.8f}" for x in row)])
    write_atomic(out_dir / f"{stem}.csv", text.getvalue())


def _remove_if_empty(directory: Path) -> None:
    try:
        directory.rmdir()
    except OSError:  # not empty (a user's file), or already gone
        pass


def created_directories(path: Path) -> list[Path]:
    """The directories that creating ``path`` (with its parents) would create, deepest first."""
    missing = []
    for p in (Path(path), *Path(path).parents):
        if p.exists():
            break
        missing.append(p)
    return missing


def remove_created(directories: list[Path]) -> None:
    """Remove ``directories`` (deepest first, from :func:`created_directories`) where empty:
    an interrupted first run leaves no empty directories behind."""
    for directory in directories:
        _remove_if_empty(directory)


def _replace_keeping_mode(path: Path, target: Path) -> None:
    if target.exists():
        os.chmod(path, target.stat().st_mode & 0o777)
    os.replace(path, target)


def write_outputs(result, out_dir: Path) -> dict:
    """Write every file of ``result`` (an ExperimentResult) into ``out_dir``; returns the scores."""
    out_dir = Path(out_dir)
    arm = result.arm
    write_atomic(out_dir / "config.yaml", dump_yaml(to_plain(result.config)))
    scores = {
        "experiment": result.config.name,
        "robot": arm.name,
        "joint_names": list(arm.joint_names),
        # the limits the joint-limit scores were computed against (file, defaults, overrides)
        "joint_limits": {"lower": arm.lower.tolist(), "upper": arm.upper.tolist()},
        "variants": {name: v.scores for name, v in result.variants.items()},
    }
    write_atomic(out_dir / "scores.json", json.dumps(scores, indent=2))
    for name, v in result.variants.items():
        timings = v.timings
        if timings is not None and timings.executable is not None:  # timing: limits or both
            write_executable(
                out_dir,
                f"{TRAJECTORY_PREFIX}{name}{EXECUTABLE_SUFFIX}",
                arm,
                timings.executable,
                timings.limits,
                timings.knots,
                result.keys.times.numpy(),
                result.keys.rate,
            )
        if result.config.timing == "limits":
            continue
        # at a boundary between geodesics the velocity jumps: qd holds the previous segment's
        # end velocity there, segment_start_qd the next one's start (what the scores use too)
        starts = v.segment_starts
        d = len(arm.joint_names)
        _write_trajectory(
            out_dir,
            f"{TRAJECTORY_PREFIX}{name}",
            v,
            arm,
            segment_start_index=np.zeros(0, np.int64) if starts is None else starts.index.numpy(),
            segment_start_qd=np.zeros((0, d)) if starts is None else starts.velocity.numpy(),
            # the path itself, to retime without solving again (pipeline/retime_run.py)
            knots=np.zeros((0, 0, d))
            if v.control_points is None
            else geodesic_knots(result.keys.q, v.control_points).numpy(),
            key_times=result.keys.times.numpy(),
            rate=np.float64(result.keys.rate),
            qdd=np.zeros((0, d)) if timings is None else timings.human_qdd.numpy(),
            torque=np.zeros((0, d)) if timings is None else timings.human_torque.numpy(),
        )
    title = f"{result.config.name} ({arm.name})"
    plot_joint_trajectories(
        out_dir / "joints.png",
        arm.joint_names,
        arm.lower.numpy(),
        arm.upper.numpy(),
        {n: (v.times.numpy(), v.q.numpy()) for n, v in result.variants.items()},
        title=title,
        assumed=assumed_limits(arm, result.config.robot.limits),
        units=["m" if kind == "prismatic" else "rad" for kind in arm.joint_types],
        velocities=_velocities(result),
        velocity_limits=arm.velocity_limits.numpy(),
    )
    hands = {n: result.in_world(v.series["hand"]) for n, v in result.variants.items()}
    reference = None
    if result.keys.hand_reference is not None:
        reference = result.in_world(result.keys.hand_reference)
    keyposes = result.in_world(result.keys.hand_targets) if result.keys.hand_targets is not None else None
    plot_hand_paths(
        out_dir / "hand_paths.png",
        hands,
        result.obstacles,
        reference,
        keyposes,
        title=title,
        held_arm=_held_arm(result),
    )
    return scores


def _velocities(result) -> dict:
    """qd of every variant's human timing (unless ``timing: limits``) and executable timing."""
    out = {}
    for name, v in result.variants.items():
        if result.config.timing != "limits":
            out[(name, False)] = (v.times.numpy(), v.qd.numpy())
        if v.timings is not None and v.timings.executable is not None:
            out[(name, True)] = (v.timings.executable.times.numpy(), v.timings.executable.qd.numpy())
    return out


def assumed_limits(arm, configured=()) -> list[bool]:
    """Per joint: are its limits assumed, neither in the robot file nor ``configured`` (the
    names of ``robot.limits``)? Continuous joints have none in the file (ARMAR-6's t23, t45
    and t67 get +-pi by default)."""
    kinds = zip(arm.joint_types, arm.joint_names, strict=True)
    return [kind == "continuous" and name not in configured for kind, name in kinds]


def _held_arm(result):
    """(label, link origins (P, 3) in the world frame, shoulder to hand) of the other arm where
    the scene holds it at ``robot.other_arm``; else None."""
    q = result.config.robot.other_arm
    if q is None or result.collision_model is None:  # (robot.other_arm needs a collision model)
        return None
    poses = other_arm_link_poses(result.arm, q)  # its moving links, shoulder to hand
    origins = torch.stack([T[:3, 3] for T in poses.values()])
    return f"{other_arm(result.arm).arm} arm (held)", result.in_world(origins)


def check_output_file(path: Path, overwrite: bool) -> None:
    """Refuse a single output file (``benchmark --out FILE``) that could not be written, or
    would silently replace one: a directory, an existing file unless ``overwrite``, a directory
    that cannot be written (a run directory is checked by :func:`prepare_output_dir`)."""
    if path.is_dir():
        raise ConfigFileError(f"--out '{path}' is a directory; give a file name such as {path / 'benchmark.json'}.")
    if path.exists() and not overwrite:
        raise ConfigFileError(f"--out '{path}' exists; pass --overwrite to replace it or choose another file.")
    check_writable(path.parent, "--out")
