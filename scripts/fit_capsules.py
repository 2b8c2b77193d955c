"""Fit capsules/boxes to ARMAR-6's collision meshes, derive the self-collision pair sets and
write the package's ``armar6_collision.json`` (geodesic_transfer/resources/data/; see
geodesic_transfer.collision_fitting.fitting)."""

import argparse
import sys
from collections import Counter

from geodesic_transfer.collision.robot_geometry import default_model_path, save_collision_model
from geodesic_transfer.collision_fitting.build import build_collision_model
from geodesic_transfer.collision_fitting.fitting import BOX_FACTOR

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--robot", default="armar6")
parser.add_argument("--out", default=None, help="output JSON (default: the package's <robot>_collision.json)")
parser.add_argument("--seed", type=int, default=0)
parser.add_argument("--samples", type=int, default=20000)
parser.add_argument("--margin", type=float, default=0.05, help="never-close margin, m")
parser.add_argument(
    "--mesh-margin", type=float, default=0.02, help="mesh_never_close threshold, m (negative: skip the mesh stages)"
)
parser.add_argument("--box-factor", type=float, default=BOX_FACTOR)
args = parser.parse_args()

model = build_collision_model(
    args.robot,
    seed=args.seed,
    samples=args.samples,
    margin=args.margin,
    mesh_margin=None if args.mesh_margin < 0 else args.mesh_margin,
    box_factor=args.box_factor,
    progress=lambda m: print(m, file=sys.stderr),
)
path = save_collision_model(model, args.out or default_model_path(args.robot))
for side in model.pairs:
    reasons = Counter(p.reason for p in model.excluded[side])
    print(f"{side}: kept {len(model.pairs[side])}, excluded {dict(reasons)}")
print(f"wrote {path}")
