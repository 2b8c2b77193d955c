"""Render a run directory to a PNG: python scripts/render_run.py RUN_DIR OUT.png [--variant inv]."""

import argparse
import sys

from geodesic_transfer.errors import EXIT_BAD_INPUT, GeodesicTransferError
from geodesic_transfer.pipeline.render_run import render_run

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("run_dir")
parser.add_argument("out")
parser.add_argument("--variant", default="inv")
parser.add_argument("--instants", type=int, default=3, help="robot snapshots along the trajectory")
args = parser.parse_args()
try:
    print(render_run(args.run_dir, args.out, variant=args.variant, instants=args.instants))
except GeodesicTransferError as error:
    print(f"error: {error}", file=sys.stderr)
    sys.exit(EXIT_BAD_INPUT)
