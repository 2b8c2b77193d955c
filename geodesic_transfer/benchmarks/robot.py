"""FK + positional Jacobian and M(q) timings for batches of 1 and 1000 (ARMAR-6 right arm)."""

from __future__ import annotations

import json
import platform
from functools import partial

import torch

from geodesic_transfer.benchmarks.timing import time_call
from geodesic_transfer.robot import load_robot


def run(batches=(1, 1000), robot: str = "armar6", arm: str = "right") -> dict:
    model = load_robot(robot, arm)
    g = torch.Generator().manual_seed(0)
    point = torch.zeros(1, 3, dtype=torch.float64)
    results = {}
    for B in batches:
        q = model.lower + (model.upper - model.lower) * torch.rand(B, model.dof, generator=g, dtype=torch.float64)
        results[f"batch_{B}"] = {
            "fk_all_links": time_call(partial(model.link_transforms, q)),
            "fk_and_hand_jacobian": time_call(partial(model.point_jacobians, q, [model.end_link], point)),
            "mass_matrix": time_call(partial(model.mass_matrix, q)),
        }
    return {
        "benchmark": "robot_kinematics_dynamics",
        "robot": model.name,
        "dof": model.dof,
        "dtype": "float64",
        "torch_threads": torch.get_num_threads(),
        "cpu": platform.processor() or platform.machine(),
        "targets_ms": {"mass_matrix_batch_1000": 20, "fk_and_jacobian_batch_1000": 5},
        "results": results,
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
