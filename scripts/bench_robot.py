"""Print FK/Jacobian/M(q) timings as JSON (see geodesic_transfer.benchmarks.robot)."""

import json

from geodesic_transfer.benchmarks.robot import run

print(json.dumps(run(), indent=2))
