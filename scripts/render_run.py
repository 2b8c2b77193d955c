"""Render a run directory to a PNG: python scripts/render_run.py RUN_DIR OUT.png [--variant inv]."""

import argparse

from geodesic_transfer.visualization.render_run import render_run

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("run_dir")
parser.add_argument("out")
parser.add_argument("--variant", default="inv")
args = parser.parse_args()
print(render_run(args.run_dir, args.out, variant=args.variant))
