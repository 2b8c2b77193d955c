"""Timing of all self-collision and obstacle distances of one arm (table obstacle).

For batches of 64 and 1000 random configurations (uniform within the joint limits): the
joint frames once, then ``SelfCollisionProvider.signed_distances`` and
``ObstacleProvider.signed_distances`` on those frames (every kept self-collision pair and
every (arm link, table) pair; ``with_closest_points``: ``.distances``, with witnesses and
normals), forward only, float64. Medians of repeated runs (and min/max) in
milliseconds, for each requested torch thread count. Targets: 5 ms (batch 64) and 30 ms
(batch 1000) with 2 threads.
"""

from __future__ import annotations

import json
import os
import platform
from typing import Any

import torch

from geodesic_transfer.benchmarks.timing import time_call, torch_threads
from geodesic_transfer.collision.obstacles import table
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.robot import load_robot

TARGETS_MS = {"batch_64": 5.0, "batch_1000": 30.0}


def run(
    batches=(64, 1000), threads=(1, 2), robot: str = "armar6", arm: str = "right", repeats: int = 30, model_path=None
) -> dict:
    model = load_collision_model(model_path)
    chain = load_robot(robot, arm)
    self_provider = SelfCollisionProvider(chain, model)
    obstacle_provider = ObstacleProvider(chain, model, [table()])
    g = torch.Generator().manual_seed(0)
    results = {}
    for n_threads in threads:
        with torch_threads(n_threads):
            per_batch = {}
            for B in batches:
                u = torch.rand(B, chain.dof, generator=g, dtype=torch.float64)
                q = chain.lower + (chain.upper - chain.lower) * u

                def with_points(q=q):
                    frames = chain.joint_frames(q)
                    return (self_provider.distances(q, frames), obstacle_provider.distances(q, frames))

                def distances_only(q=q):
                    frames = chain.joint_frames(q)
                    return (self_provider.signed_distances(q, frames), obstacle_provider.signed_distances(q, frames))

                with torch.no_grad():
                    timing: dict[str, Any] = time_call(distances_only, repeats=repeats)
                    timing["with_closest_points"] = time_call(with_points, repeats=repeats)
                timing["target_ms"] = TARGETS_MS.get(f"batch_{B}")
                per_batch[f"batch_{B}"] = timing
        results[f"threads_{n_threads}"] = per_batch
    return {
        "benchmark": "collision_distances",
        "robot": chain.name,
        "regions": {"self": self_provider.num_regions, "obstacle": obstacle_provider.num_regions},
        "obstacles": [ob.to_config() for ob in obstacle_provider.obstacles],
        "dtype": "float64",
        "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "targets_ms": TARGETS_MS,
        "results": results,
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
