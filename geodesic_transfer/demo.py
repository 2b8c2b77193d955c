"""The main job until the transfer pipeline lands: one ARMAR-6 geodesic under three metrics.

Reads a small YAML scene (see ``configs/demo.yaml``), solves the geodesic from ``start`` to
``goal`` under M, M + exponential barriers and M + inverse barriers (joint limits and a
hand/sphere obstacle), checks every path densely against the joint limits and the
obstacle, and writes ``scores.json`` and one CSV per variant into the output directory.
"""

from __future__ import annotations

import csv
import json
import os
import tempfile
from pathlib import Path

import torch
import yaml

from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.geodesics.bvp import SolverSettings, solve_geodesic
from geodesic_transfer.geodesics.constraints import Check, Constraints
from geodesic_transfer.metrics import JointLimitMetric, KineticEnergyMetric, TaskSpaceRegionMetric, make_barrier
from geodesic_transfer.metrics.task_space import PointSphereProvider
from geodesic_transfer.robot import load_robot

KEYS = {"robot", "arm", "start", "goal", "obstacle", "hand_radius", "variants", "solver"}
DEFAULT_CONFIG = Path(__file__).resolve().parents[1] / "configs" / "demo.yaml"


def load_config(path: Path) -> dict:
    if not path.is_file():
        raise ConfigFileError(f"config file '{path}' does not exist.")
    config = yaml.safe_load(path.read_text())
    if not isinstance(config, dict):
        raise ConfigFileError(f"{path}: the top level must be a mapping of {sorted(KEYS)}.")
    unknown = set(config) - KEYS
    if unknown:
        raise ConfigFileError(f"{path}: unknown key(s) {sorted(unknown)}; allowed: {sorted(KEYS)}.")
    missing = KEYS - set(config) - {"solver"}
    if missing:
        raise ConfigFileError(f"{path}: missing key(s) {sorted(missing)}.")
    for key in ("start", "goal"):
        if not isinstance(config[key], list) or not all(isinstance(v, int | float) for v in config[key]):
            raise ConfigFileError(f"{path}: '{key}' must be a list of numbers (rad).")
    radius = config["obstacle"].get("radius") if isinstance(config["obstacle"], dict) else None
    if not isinstance(radius, int | float) or radius <= 0:
        raise ConfigFileError(f"{path}: 'obstacle.radius' must be a positive number (m).")
    return config


def _write_atomic(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w", newline="") as handle:
            write(handle)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def run_demo(config_path: Path, out_dir: Path) -> dict:
    config = load_config(config_path)
    arm = load_robot(config["robot"], config["arm"])
    q0 = torch.tensor([config["start"]], dtype=torch.float64)
    q1 = torch.tensor([config["goal"]], dtype=torch.float64)
    sphere = PointSphereProvider(arm, [arm.end_link], [[0.0, 0.0, 0.0]], [config["hand_radius"]],
                                 [config["obstacle"]["center"]], [config["obstacle"]["radius"]])
    checks = Constraints((Constraints.joint_limits(arm.lower, arm.upper),
                          Check("obstacle", lambda q: sphere.distances(q).distance)))
    settings = SolverSettings(**config.get("solver", {}))
    M = KineticEnergyMetric(arm)
    out_dir.mkdir(parents=True, exist_ok=True)
    dense = torch.linspace(0.0, 1.0, 10 * settings.num_samples + 1, dtype=torch.float64)
    scores = {}
    for name, params in config["variants"].items():
        if name == "kinetic":
            metric = M
        else:
            barrier = make_barrier(name, **params)
            metric = (M + JointLimitMetric(arm.lower, arm.upper, barrier, floor=1e-3)
                      + TaskSpaceRegionMetric(arm, sphere, barrier, floor=1e-3))
        solution = solve_geodesic(metric, q0, q1, settings)
        q = solution.positions(dense)[0]
        qd = solution.spline.velocities(dense)[0]
        clearances = checks.clearances(q)
        weights = torch.full((len(dense),), 1.0 / len(dense), dtype=torch.float64)
        scores[name] = {
            "joint_limit_violation_pct": round(100 * float((clearances["joint_limits"] <= 0).double().mean()), 2),
            "obstacle_collision_pct": round(100 * float((clearances["obstacle"] <= 0).double().mean()), 2),
            "min_obstacle_distance_m": round(float(clearances["obstacle"].min()), 5),
            "length_kinetic": round(float(M.curve_length(q[None], qd[None], weights)), 4),
            "certified": bool(solution.certified[0]),
            "converged": bool(solution.converged[0]),
            "iterations": int(solution.iterations[0]),
            "solve_seconds": round(solution.seconds, 3),
            "reason": solution.reasons[0],
        }

        def write_csv(handle, q=q):
            writer = csv.writer(handle)
            writer.writerow(["s", *arm.joint_names])
            for s, row in zip(dense.tolist(), q.tolist(), strict=True):
                writer.writerow([f"{s:.6f}", *(f"{v:.8f}" for v in row)])

        _write_atomic(out_dir / f"path_{name}.csv", write_csv)
    report = {"config": str(config_path), "robot": arm.name, "variants": scores}
    _write_atomic(out_dir / "scores.json", lambda h: json.dump(report, h, indent=2))
    return report
