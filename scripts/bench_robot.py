"""Print FK/Jacobian/M(q) timings as JSON (see geodesic_transfer.benchmarks.robot)."""

import json

from geodesic_transfer.benchmarks.robot import run
from geodesic_transfer.runtime import configure_threads

configure_threads()  # as the CLI: one torch thread unless GEODESIC_TRANSFER_THREADS says otherwise

print(json.dumps(run(), indent=2))
