"""The executable trajectory's files, and retiming an earlier run without solving again.

``trajectory_<variant>_executable.npz`` holds ``times`` (T,) s, ``q``, ``qd``, ``qdd`` (T, d)
and ``torque`` (T, d) N m, the limits it was timed under (``velocity_limits``,
``acceleration_limits``, ``effort_limits`` (inf: not constrained), ``gravity``), the
geodesics' ``knots`` (G, K+2, d), ``key_times`` (G+1,) s of the human timing, ``rate`` Hz,
``segment_start`` (G,) and ``segment_durations`` (G,) s. The ``.csv`` has one row per sample:
``time_s``, then q, qd, qdd and torque of every joint. The knots are the whole path:
:func:`retime_run` retimes a run's geodesics under other limits from them alone.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import torch

from geodesic_transfer.errors import RunDirectoryError
from geodesic_transfer.files import write_atomic
from geodesic_transfer.timing.limits import DynamicLimits
from geodesic_transfer.timing.ratios import limit_ratios
from geodesic_transfer.timing.retime import ExecutableTrajectory, retime_geodesics


def executable_npz(arm, executable: ExecutableTrajectory, limits: DynamicLimits, knots, key_times, rate) -> bytes:
    buffer = io.BytesIO()
    np.savez(
        buffer,
        times=executable.times.numpy(),
        q=executable.q.numpy(),
        qd=executable.qd.numpy(),
        qdd=executable.qdd.numpy(),
        torque=executable.torque.numpy(),
        joint_names=np.array(arm.joint_names),
        velocity_limits=limits.velocity.numpy(),
        acceleration_limits=limits.acceleration.numpy(),
        effort_limits=limits.effort.numpy(),
        gravity=np.array(limits.gravity),
        knots=knots.numpy(),
        key_times=np.asarray(key_times, dtype=np.float64),
        rate=np.float64(rate),
        segment_start=executable.segment_start.numpy(),
        segment_durations=executable.segment_durations.numpy(),
    )
    return buffer.getvalue()


def executable_csv(arm, executable: ExecutableTrajectory) -> str:
    text = io.StringIO()
    writer = csv.writer(text)
    names = arm.joint_names
    writer.writerow(["time_s"] + [f"{kind}_{n}" for kind in ("q", "qd", "qdd", "torque") for n in names])
    rows = torch.cat([executable.q, executable.qd, executable.qdd, executable.torque], 1).tolist()
    for t, row in zip(executable.times.tolist(), rows, strict=True):
        writer.writerow([f"{t:.4f}", *(f"{x:.8g}" for x in row)])
    return text.getvalue()


def write_executable(out_dir: Path, stem: str, arm, executable, limits, knots, key_times, rate) -> None:
    """Write ``<stem>.npz`` and ``<stem>.csv`` into ``out_dir``."""
    write_atomic(Path(out_dir) / f"{stem}.npz", executable_npz(arm, executable, limits, knots, key_times, rate))
    write_atomic(Path(out_dir) / f"{stem}.csv", executable_csv(arm, executable))


def retime_run(run_dir: Path, limits: DynamicLimits | None = None, variants=None, log=print) -> dict:
    """Retime the geodesics of an earlier run in ``run_dir`` (from the knots in its
    ``trajectory_<variant>.npz`` files, no solve) under ``limits`` (default: those of its
    ``config.yaml``), write ``trajectory_<variant>_executable.npz/csv`` there and return the
    scores per variant (duration, ratios)."""
    from geodesic_transfer.config.experiment import load_experiment
    from geodesic_transfer.pipeline.executable import EXECUTABLE_SUFFIX, limits_from_config
    from geodesic_transfer.pipeline.experiment import build_arm
    from geodesic_transfer.pipeline.outputs import TRAJECTORY_PREFIX

    run_dir = Path(run_dir)
    if not (run_dir / "config.yaml").is_file():
        raise RunDirectoryError(f"'{run_dir}' holds no config.yaml: give the output directory of a run.")
    config = load_experiment(run_dir / "config.yaml")
    arm = build_arm(config)
    limits = limits or limits_from_config(arm, config)
    names = list(variants) if variants else list(config.variants)
    out = {}
    for name in names:
        path = run_dir / f"{TRAJECTORY_PREFIX}{name}.npz"
        if not path.is_file():
            path = run_dir / f"{TRAJECTORY_PREFIX}{name}{EXECUTABLE_SUFFIX}.npz"
        if not path.is_file():
            raise RunDirectoryError(
                f"'{run_dir}' holds no trajectory of variant '{name}'; variants: {', '.join(config.variants)}."
            )
        with np.load(path) as data:
            if "knots" not in data or not len(data["knots"]):
                log(f"{name}: no geodesics to retime (CollisionIK, or a run written before knots were saved)")
                continue
            knots = torch.as_tensor(data["knots"])
            key_times, rate = data["key_times"], float(data["rate"])
        executable = retime_geodesics(arm, knots, limits, rate)
        write_executable(
            run_dir, f"{TRAJECTORY_PREFIX}{name}{EXECUTABLE_SUFFIX}", arm, executable, limits, knots, key_times, rate
        )
        human = float(key_times[-1] - key_times[0])
        out[name] = {
            "executable_duration_s": round(executable.duration, 4),
            "duration_ratio": round(executable.duration / human, 4) if human > 0 else None,
            **{
                f"executable_{k}": v
                for k, v in limit_ratios(executable.qd, executable.qdd, executable.torque, limits).items()
            },
        }
        log(f"{name}: {executable.duration:.2f} s ({out[name]['duration_ratio']}x the human's {human:.2f} s)")
    return out
