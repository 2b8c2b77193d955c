"""Wall time per 8-DoF ARMAR-6 geodesic under M + joint limits + one obstacle region.

The obstacle is a sphere of 10 cm radius placed at the hand position of the straight-line
midpoint, offset 15 cm, against a 6 cm sphere around the hand: every problem has to deal
with it. Reports the median and spread over problems solved one at a time, and the
throughput of one batched call of up to 32 problems (those whose end points clear the
shared obstacle; 30 of them with the default seed).
"""

from __future__ import annotations

import json
import statistics
import time

import torch

from geodesic_transfer.geodesics.bvp import SolverSettings, solve_geodesic
from geodesic_transfer.metrics import JointLimitMetric, KineticEnergyMetric, TaskSpaceRegionMetric, make_barrier
from geodesic_transfer.metrics.task_space import PointSphereProvider
from geodesic_transfer.robot import load_robot


def problems(arm, n: int, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    mid, half = (arm.lower + arm.upper) / 2, (arm.upper - arm.lower) / 2
    q0 = mid + 0.6 * half * (2 * torch.rand(n, arm.dof, generator=g, dtype=torch.float64) - 1)
    q1 = mid + 0.6 * half * (2 * torch.rand(n, arm.dof, generator=g, dtype=torch.float64) - 1)
    hand_mid = arm.link_pose((q0 + q1) / 2)[:, :3, 3]
    offset = torch.nn.functional.normalize(torch.randn(n, 3, generator=g, dtype=torch.float64), dim=-1)
    centers = hand_mid + 0.15 * offset
    return q0, q1, centers


def metric_for(arm, center):
    barrier = make_barrier("inv", sigma=1.0)
    sphere = PointSphereProvider(arm, [arm.end_link], [[0.0, 0.0, 0.0]], [0.06], center[None], [0.10])
    return (
        KineticEnergyMetric(arm)
        + JointLimitMetric(arm.lower, arm.upper, barrier, floor=1e-3)
        + TaskSpaceRegionMetric(arm, sphere, barrier, floor=1e-3)
    )


def run(single: int = 16, batch: int = 32, settings: SolverSettings | None = None) -> dict:
    arm = load_robot("armar6", "right")
    settings = settings or SolverSettings()
    q0, q1, centers = problems(arm, max(single, batch))
    times, iterations, success = [], [], 0
    solve_geodesic(metric_for(arm, centers[0]), q0[0], q1[0], settings)  # warm-up
    for i in range(single):
        metric = metric_for(arm, centers[i])
        start = time.perf_counter()
        sol = solve_geodesic(metric, q0[i], q1[i], settings)
        times.append(time.perf_counter() - start)
        iterations.append(int(sol.iterations[0]))
        success += int(sol.success[0])
    # batch: one shared obstacle so that the batch is one metric
    metric = metric_for(arm, centers[0])
    clear = metric.terms[2].region_distances(torch.cat([q0[:batch], q1[:batch]])).min(-1).values > 0
    keep = clear[:batch] & clear[batch:]
    start = time.perf_counter()
    sol = solve_geodesic(metric, q0[:batch][keep], q1[:batch][keep], settings)
    batch_seconds = time.perf_counter() - start
    return {
        "benchmark": "geodesic_armar6_right",
        "metric": "M + joint limits (inv, sigma=1) + one hand/sphere obstacle region (inv, sigma=1)",
        "settings": {
            "K": settings.num_control_points,
            "N": settings.num_samples,
            "max_iterations": settings.max_iterations,
            "optimizer": "batched L-BFGS",
        },
        "torch_threads": torch.get_num_threads(),
        "single": {
            "problems": single,
            "median_s": round(statistics.median(times), 4),
            "min_s": round(min(times), 4),
            "max_s": round(max(times), 4),
            "median_iterations": statistics.median(iterations),
            "success": success,
        },
        "batch": {
            "problems": int(keep.sum()),
            "seconds": round(batch_seconds, 4),
            "geodesics_per_s": round(int(keep.sum()) / batch_seconds, 2),
            "median_iterations": float(sol.iterations.double().median()),
            "success": int(sol.success.sum()),
        },
        "targets": {"single_median_s": 0.25, "batch_geodesics_per_s": 20},
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
