"""Render the fitted capsules/boxes over ARMAR-6's collision meshes at a few poses to
runs/capsules/*.png (see geodesic_transfer.collision_fitting.render.render_poses)."""

import argparse

from geodesic_transfer.collision.obstacles import table
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.collision_fitting.render import render_poses

# Joint values (rad) found by IK in the tests' hand-picked poses (tests/collision).
POSES = {
    "zero": {},
    "arms_down": {
        "right": [0.855, -0.163, -0.24, 0.988, 0.716, -0.229, -0.108, -0.762],
        "left": [0.855, -0.163, -0.24, 0.988, 0.716, -0.229, -0.108, -0.762],
    },
    "arms_crossed": {
        "right": [0.911, 0.826, 0.405, 1.473, 1.899, -0.618, -0.64, -0.937],
        "left": [-1.027, -0.544, 0.516, 0.062, 2.159, -0.293, -0.388, -0.811],
    },
    "hand_above_table": {"right": [0.211, 1.004, 0.448, 1.479, 1.996, -0.258, -0.64, -1.52]},
}

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--out", default="runs/capsules")
parser.add_argument("--model", default=None, help="collision JSON (default: the package's armar6_collision.json)")
args = parser.parse_args()
for path in render_poses(load_collision_model(args.model), POSES, args.out, obstacles=[table()]):
    print(path)
