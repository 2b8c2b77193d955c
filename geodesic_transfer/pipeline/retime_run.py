"""Retime an earlier run without solving again: its geodesics' knots (the whole path, saved in
``trajectory_<variant>.npz``) under other velocity, acceleration and torque limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.errors import RunDirectoryError
from geodesic_transfer.pipeline.executable import EXECUTABLE_SUFFIX, limits_from_config
from geodesic_transfer.pipeline.experiment import build_arm
from geodesic_transfer.pipeline.outputs import TRAJECTORY_PREFIX
from geodesic_transfer.timing import DynamicLimits, limit_ratios, retime_geodesics
from geodesic_transfer.timing.files import write_executable


def retime_run(run_dir: Path, limits: DynamicLimits | None = None, variants=None, log=print) -> dict:
    """Retime the geodesics of an earlier run in ``run_dir`` (from the knots in its
    ``trajectory_<variant>.npz`` files, no solve) under ``limits`` (default: those of its
    ``config.yaml``), write ``trajectory_<variant>_executable.npz/csv`` there and return the
    scores per variant (duration, ratios)."""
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
