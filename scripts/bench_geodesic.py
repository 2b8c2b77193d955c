"""Print ARMAR-6 geodesic solve timings as JSON (see geodesic_transfer.benchmarks.geodesic)."""

import json

from geodesic_transfer.benchmarks.geodesic import run

print(json.dumps(run(), indent=2))
