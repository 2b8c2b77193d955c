"""Print retargeting-stage timings as JSON (see geodesic_transfer.benchmarks.retarget)."""

import json
import sys

from geodesic_transfer.benchmarks.retarget import run
from geodesic_transfer.runtime import configure_threads

configure_threads()  # as the CLI: one torch thread unless GEODESIC_TRANSFER_THREADS says otherwise

threads = tuple(int(n) for n in sys.argv[1:]) or (1,)
print(json.dumps(run(threads=threads), indent=2))
