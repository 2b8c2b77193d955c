"""Print ARMAR-6 geodesic solve timings as JSON (see geodesic_transfer.benchmarks.geodesic)."""

import json

from geodesic_transfer.benchmarks.geodesic import run
from geodesic_transfer.runtime import configure_threads

configure_threads()  # as the CLI: one torch thread unless GEODESIC_TRANSFER_THREADS says otherwise

print(json.dumps(run(), indent=2))
