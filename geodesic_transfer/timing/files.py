"""The executable trajectory's files.

``trajectory_<variant>_executable.npz`` holds ``times`` (T,) s, ``q``, ``qd``, ``qdd`` (T, d)
and ``torque`` (T, d) N m, the limits it was timed under (``velocity_limits``,
``acceleration_limits``, ``effort_limits`` (inf: not constrained), ``gravity``), the
geodesics' ``knots`` (G, K+2, d), ``key_times`` (G+1,) s of the human timing, ``rate`` Hz,
``segment_start`` (G,) and ``segment_durations`` (G,) s. The ``.csv`` has one row per sample:
``time_s``, then q, qd, qdd and torque of every joint. The knots are the whole path:
:func:`geodesic_transfer.pipeline.retime_run.retime_run` retimes a run's geodesics under
other limits from them alone.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import torch

from geodesic_transfer.files import write_atomic
from geodesic_transfer.timing.limits import DynamicLimits
from geodesic_transfer.timing.retime import ExecutableTrajectory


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
