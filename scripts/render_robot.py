"""Render ARMAR-6 at two configurations with a made-up hand path to runs/render/armar6.png
(and, with --capsules, its collision capsules to runs/render/armar6_capsules.png)."""

import argparse
import json
import math
from pathlib import Path

import numpy as np
import torch

from geodesic_transfer.collision.robot_geometry import default_model_path
from geodesic_transfer.robot import load_robot
from geodesic_transfer.visualization.meshes import robot_link_meshes
from geodesic_transfer.visualization.render import render_robot_png

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--out", default="runs/render/armar6.png")
parser.add_argument("--collision", action="store_true", help="draw the collision meshes")
parser.add_argument("--capsules", action="store_true", help="also render the capsules PNG")
parser.add_argument("--elev", type=float, default=14.0)
parser.add_argument("--azim", type=float, default=60.0)
args = parser.parse_args()

robot = load_robot("armar6", "right")
meshes = robot_link_meshes(robot, kind="collision" if args.collision else "visual", max_faces_per_link=2500)
d = math.radians
q_a = torch.tensor([d(10), d(20), d(5), d(-10), d(40), d(0), d(0), d(0)], dtype=torch.float64)
q_b = torch.tensor([d(9), d(40), d(9), d(73), d(30), d(51), d(-5), d(72)], dtype=torch.float64)
s = torch.linspace(0, 1, 120, dtype=torch.float64)[:, None]
q_path = q_a + (0.5 - 0.5 * torch.cos(math.pi * s)) * (q_b - q_a)
hand = robot.link_pose(q_path, robot.end_link)[:, :3, 3].numpy()
bump = np.sin(np.pi * s.numpy()) * np.array([0.0, -0.10, 0.12])  # a made-up human path
human = hand + bump


def poses(q):
    return {name: T.numpy() for name, T in robot.forward_kinematics(q).items()}


configs = [poses(q_a), poses(q_b)]
common = dict(
    hand_paths={"robot hand (interpolated)": hand, "human hand (made up)": human},
    view=(args.elev, args.azim),
    size=(1600, 900),
    panel_titles=["configuration A", "configuration B"],
)
out = render_robot_png(args.out, meshes, configs, title="ARMAR-6, right arm", **common)
print(f"wrote {out}")
if args.capsules:
    data = json.loads(default_model_path().read_text())
    capsules = {}
    for link, body in data["bodies"].items():
        parts = body.get("parts", [body])
        caps = [(p["a"], p["b"], p["radius"]) for p in parts if p["type"] == "capsule"]
        if caps:
            capsules[link] = caps
    out2 = render_robot_png(
        Path(args.out).with_name("armar6_capsules.png"),
        meshes,
        configs,
        capsules=capsules,
        title="ARMAR-6 with collision capsules",
        **common,
    )
    print(f"wrote {out2}")
