"""Wall time of the retargeting stage on the paper's reaching motion.

take_book_from_shelf_right_arm_01 (424 frames, right arm): load the MMM XML, segment the arm
into human-metric geodesics (distance 'joint', default tolerance 0.15 rad), map the boundary
hand poses to ARMAR-6's right arm and solve their IK. Medians of ``repeats`` runs (after one
warm-up run) per stage and in total, for each requested torch thread count; the Euclidean
baseline segmentation is timed alongside. Target: under 5 s in total.
"""

from __future__ import annotations

import json
import platform
import statistics
import time
import warnings
from pathlib import Path

from geodesic_transfer.benchmarks.timing import torch_threads
from geodesic_transfer.config.data_dir import data_root, no_data_dir_message
from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.motion import load_motion
from geodesic_transfer.retarget import ReachabilityWarning, map_key_poses, solve_key_configurations
from geodesic_transfer.robot import load_robot
from geodesic_transfer.segmentation import segment_motion

MOTION = "take_book_from_shelf_right_arm_01.xml"
TARGET_S = 5.0


def _one_run(path: Path, arm, tolerance: float, method: str, distance: str, robot_shoulder_link: str | None) -> dict:
    t0 = time.perf_counter()
    motion = load_motion(path)
    t1 = time.perf_counter()
    seg = segment_motion(motion, "right", tolerance=tolerance, method=method, distance=distance)
    t2 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ReachabilityWarning)
        kp = map_key_poses(motion, "right", arm, seg.boundaries, robot_shoulder_link=robot_shoulder_link)
        rk = solve_key_configurations(arm, kp)
    t3 = time.perf_counter()
    return {
        "load_s": t1 - t0,
        "segmentation_s": t2 - t1,
        "keyposes_ik_s": t3 - t2,
        "total_s": t3 - t0,
        "segments": seg.num_segments,
        "max_deviation": seg.worst_deviation,
        "unreachable": rk.num_unreachable,
        "max_reachable_residual_mm": 1e3 * float(rk.residuals_m[rk.reachable].max()),
    }


def run(
    data_dir: str | Path | None = None,
    repeats: int = 3,
    threads=(1,),
    tolerance: float = 0.15,
    distance: str = "joint",
    robot_shoulder_link: str | None = None,
) -> dict:
    root = data_root(data_dir)
    if root is None:
        raise ConfigFileError(no_data_dir_message(f"the benchmark's motion 'kit/{MOTION}'"))
    path = root / "kit" / MOTION
    arm = load_robot("armar6", "right")
    results = {}
    for n in threads:
        with torch_threads(n):
            per_method = {}
            for method in ("riemannian", "euclidean"):
                _one_run(path, arm, tolerance, method, distance, robot_shoulder_link)  # warm-up
                runs = [_one_run(path, arm, tolerance, method, distance, robot_shoulder_link) for _ in range(repeats)]
                summary = {
                    k: round(statistics.median(r[k] for r in runs), 4)
                    for k in ("load_s", "segmentation_s", "keyposes_ik_s", "total_s")
                }
                summary["total_min_s"] = round(min(r["total_s"] for r in runs), 4)
                summary["total_max_s"] = round(max(r["total_s"] for r in runs), 4)
                for k in ("segments", "unreachable"):
                    summary[k] = runs[-1][k]
                summary["max_deviation"] = round(runs[-1]["max_deviation"], 5)
                summary["max_reachable_residual_mm"] = round(runs[-1]["max_reachable_residual_mm"], 5)
                per_method[method] = summary
        results[f"threads_{n}"] = per_method
    return {
        "benchmark": "retarget_take_book_right",
        "motion": MOTION,
        "stages": "load_motion + segment_motion + map_key_poses + solve_key_configurations",
        "segmentation": {"tolerance": tolerance, "distance": distance, "min_segment_frames": 5},
        "robot_arm": arm.name,
        "robot_shoulder_link": robot_shoulder_link or arm.shoulder_link,
        "repeats": repeats,
        "statistic": "median",
        "cpu": platform.processor() or platform.machine(),
        "target_total_s": TARGET_S,
        "results": results,
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
