"""Print collision-distance timings as JSON (see geodesic_transfer.benchmarks.collision).

Usage: python scripts/bench_collision.py [--threads 1 2] [--out runs/bench_collision.json]
"""

import argparse
import json
from pathlib import Path

from geodesic_transfer.benchmarks.collision import run

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--threads", type=int, nargs="+", default=[2])
parser.add_argument("--repeats", type=int, default=30)
parser.add_argument("--out", default=None)
args = parser.parse_args()
result = run(threads=tuple(args.threads), repeats=args.repeats)
text = json.dumps(result, indent=2)
print(text)
if args.out:
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text + "\n")
