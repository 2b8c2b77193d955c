"""Both arms of a two-handed motion solved jointly (one 16-joint geodesic per common segment)
against the two sequential one-arm solves, per motion:

    python scripts/bench_two_arms.py --out docs/bench_two_arms.json [--motions Trial_75.xml,Trial_76.xml]
        [--scenes arms_crossing_both]

For each motion (from $GEODESIC_TRANSFER_DATA/kit) and variant: the joint solve's joint-limit,
self-collision (arm-arm included) and arm-arm violation percentages, its certificate (dense
samples of the joint model) and solve time; beside them the sequential solves' own scores,
their arm-arm contact along both executed trajectories (``two_arms.json`` of
``transfer --arm both --sequential``) and the sum of the two solve times. Solve times are the
solver's (``solve_seconds``: the geodesics and their timing), wall times the whole run's
(retargeting included), all in one process on the same machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import torch

from geodesic_transfer.config.loading import load_experiment_file
from geodesic_transfer.config.transfer import arm_configs, transfer_mapping
from geodesic_transfer.pipeline.experiment import run_experiment
from geodesic_transfer.pipeline.joint_arms import run_two_arms, split_config
from geodesic_transfer.pipeline.two_arms import two_arm_report
from geodesic_transfer.resources import TRANSFER_CONFIG, shipped_config

REPO_ROOT = Path(__file__).resolve().parents[1]
KIT = Path(os.environ.get("GEODESIC_TRANSFER_DATA", REPO_ROOT.parent / "shared" / "data")) / "kit"  # checkout default
SEQUENTIAL_KEYS = (
    "certified",
    "joint_limit_violation_pct",
    "self_collision_pct",
    "obstacle_collision_pct",
    "solve_seconds",
)


def bench(motion: Path | None, variants: str, scene: str | None = None) -> dict:
    """A motion (``transfer --arm both``) or a shipped scene of both arms (``scene``)."""
    if scene is not None:
        configs = split_config(load_experiment_file(scene))
    else:
        assert motion is not None
        configs = arm_configs(transfer_mapping(shipped_config(TRANSFER_CONFIG), motion, variants=variants), "both")
    started = time.perf_counter()
    joint = run_two_arms(configs, log=print)
    joint_wall = time.perf_counter() - started
    started = time.perf_counter()
    sequential = {side: run_experiment(configs[side], log=print) for side in ("right", "left")}
    sequential_wall = time.perf_counter() - started
    contact = two_arm_report(sequential["right"], sequential["left"])["variants"]
    out: dict = {
        "motion": scene if motion is None else motion.name,
        "common_key_frames": len(joint.scene.key_configurations.q),
        "segments_per_arm": {side: len(r.keys.q) - 1 for side, r in sequential.items()},
        "joint_wall_s": round(joint_wall, 2),
        "sequential_wall_s": round(sequential_wall, 2),
        "variants": {},
    }
    for name, result in joint.variants.items():
        s = result.scores
        seq = {side: {k: r.variants[name].scores[k] for k in SEQUENTIAL_KEYS} for side, r in sequential.items()}
        seq_seconds = sum(v["solve_seconds"] for v in seq.values())
        out["variants"][name] = {
            "joint": {
                "certified": s["certified"],
                "joint_limit_violation_pct": s["joint_limit_violation_pct"],
                "self_collision_pct": s["self_collision_pct"],
                "arm_arm_collision_pct": s["arm_arm_collision_pct"],
                "arm_arm_min_distance_m": s["arm_arm_min_distance_m"],
                "obstacle_collision_pct": s["obstacle_collision_pct"],
                "geodesics": s["geodesics"],
                "solve_seconds": s["solve_seconds"],
            },
            "sequential": {
                **seq,
                "arm_arm_collision_pct": contact[name].get("arm_arm_collision_pct"),
                "arm_arm_min_distance_m": contact[name].get("arm_arm_min_distance_m"),
                "solve_seconds_both": round(seq_seconds, 3),
            },
            "joint_over_sequential_solve_time": round(s["solve_seconds"] / seq_seconds, 3) if seq_seconds else None,
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="the benchmark JSON to write")
    parser.add_argument(
        "--motions", default="Trial_75.xml,Trial_76.xml", help="comma-separated files of the kit folder"
    )
    parser.add_argument("--scenes", default="", help="comma-separated shipped configs of both arms (robot.arm: both)")
    parser.add_argument("--variants", default="kinetic,inv", help="comma-separated variants of the transfer config")
    args = parser.parse_args()
    results = [bench(KIT / name.strip(), args.variants) for name in args.motions.split(",") if name.strip()]
    results += [bench(None, args.variants, name.strip()) for name in args.scenes.split(",") if name.strip()]
    report = {
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "torch_threads": torch.get_num_threads()},
        "motions": results,
    }
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
