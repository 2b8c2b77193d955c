"""Check a robot's collision model against its URDF geometry: the fraction of collision-mesh
vertices outside their link's body, and, at POSES random configurations of all arms (uniform
within the limits), whether every kept self-collision pair's model distance stays at or below
coal's distance between the original meshes (conservative). Prints one JSON report.

Usage: ``python scripts/check_collision_model.py ROBOT [--poses 1000] [--seed 11] [--model FILE]``.
"""

import argparse
import json
import time

import numpy as np

from geodesic_transfer.collision.link_meshes import link_mesh_triangles
from geodesic_transfer.collision.mesh_check import MeshPairChecker
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.collision_fitting.pairs import link_poses, pair_distance_matrix, sample_configurations
from geodesic_transfer.robot.registry import load_robot, robot_spec

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("robot")
parser.add_argument("--poses", type=int, default=1000)
parser.add_argument("--seed", type=int, default=11)
parser.add_argument("--model", default=None, help="collision model JSON (default: the robot entry's)")
args = parser.parse_args()

spec = robot_spec(args.robot)
arms = {side: load_robot(args.robot, side) for side in spec.arms}
model = load_collision_model(args.model, robot=spec.name, links=next(iter(arms.values())).link_names)
urdf = next(iter(arms.values())).urdf
outside = {}
for link, body in model.bodies.items():
    vertices = np.concatenate([v for v, _ in link_mesh_triangles(urdf, link)])
    outside[link] = float((body.outside_distance(vertices) > 1e-6).mean())
start = time.perf_counter()
samples = sample_configurations(arms, args.poses, args.seed, spec.torso.range if spec.torso else (0.0, 0.0))
checker = MeshPairChecker(urdf)
report: dict = {"robot": spec.name, "poses": args.poses, "seed": args.seed}
report["vertex_fraction_outside_max"] = max(outside.values())
report["links_with_vertices_outside"] = {k: v for k, v in outside.items() if v}
for side in arms:
    pairs = [(p.link_a, p.link_b) for p in model.self_pairs(side)]
    capsule = pair_distance_matrix(arms, model, pairs, samples, torso=spec.torso).numpy()
    worst, violations, contacts = -np.inf, 0, 0
    for k, pair in enumerate(pairs):
        poses = link_poses(arms, pair, samples, slice(None), spec.torso)
        hit, mesh = checker.check(*pair, poses[pair[0]].numpy(), poses[pair[1]].numpy())
        mesh = np.where(hit, 0.0, mesh)
        excess = capsule[:, k] - mesh
        worst = max(worst, float(excess.max()))
        violations += int((excess > 1e-6).sum())
        contacts += int(hit.sum())
    report[side] = {
        "pairs": len(pairs),
        "pair_poses": len(pairs) * args.poses,
        "non_conservative": violations,
        "max_model_minus_mesh_m": worst,
        "mesh_contacts": contacts,
    }
report["seconds"] = round(time.perf_counter() - start, 1)
print(json.dumps(report, indent=1))
