"""Cost of retiming (``geodesic-transfer benchmark --retiming``): TOPP-RA wall time per
geodesic of a motion transfer, and what stopping at every key pose costs against passing
the keys as fast as the limits allow (a lower bound for any blending)."""

from __future__ import annotations

import statistics
import time
from dataclasses import replace
from typing import Any

from geodesic_transfer.config.loading import load_shipped_experiment
from geodesic_transfer.errors import ConfigurationError
from geodesic_transfer.pipeline.executable import geodesic_knots, limits_from_config
from geodesic_transfer.pipeline.experiment import run_experiment
from geodesic_transfer.robot.inverse_dynamics import InverseDynamics
from geodesic_transfer.timing.retime import DEFAULT_GRIDPOINTS, retime_path


def run(scene: str = "waving_long", variant: str = "kinetic", *, data_dir=None) -> dict:
    """Solve ``scene``'s ``variant`` once (human timing), then retime each geodesic with
    ``boundary='stop'`` and ``'free'``; seconds are wall times of :func:`retime_path`."""
    config = load_shipped_experiment(scene, mesh_check=False, data_dir=data_dir)
    config = replace(config, variants={variant: config.variants[variant]}, timing="human")
    result = run_experiment(config, log=lambda m: None)
    arm, keys = result.arm, result.keys
    control_points = result.variants[variant].control_points
    if control_points is None:
        raise ConfigurationError(f"variant '{variant}' solves no geodesics (collision_ik): retime a geodesic variant")
    knots = geodesic_knots(keys.q, control_points)
    limits = limits_from_config(arm, config)
    dynamics = InverseDynamics(arm, limits.gravity)
    report: dict[str, Any] = {
        "scene": scene,
        "variant": variant,
        "geodesics": len(knots),
        "gridpoints": DEFAULT_GRIDPOINTS,
    }
    for boundary in ("stop", "free"):
        seconds, duration = [], 0.0
        for g in range(len(knots)):
            start = time.perf_counter()
            traj = retime_path(knots[g], limits, dynamics, boundary=boundary)
            seconds.append(time.perf_counter() - start)
            duration += float(traj.duration)
        report[boundary] = {
            "duration_s": round(duration, 3),
            "seconds_per_geodesic_median": round(statistics.median(seconds), 4),
            "seconds_per_geodesic_min": round(min(seconds), 4),
            "seconds_per_geodesic_max": round(max(seconds), 4),
            "seconds_total": round(sum(seconds), 3),
        }
    human = float(keys.times[-1])
    report["human_duration_s"] = round(human, 3)
    report["duration_ratio_stop"] = round(report["stop"]["duration_s"] / human, 3)
    report["duration_ratio_free"] = round(report["free"]["duration_s"] / human, 3)
    report["stop_over_free"] = round(report["stop"]["duration_s"] / report["free"]["duration_s"], 3)
    return report
