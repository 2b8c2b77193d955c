"""Print retargeting-stage timings as JSON (see geodesic_transfer.benchmarks.retarget)."""

import json
import sys

from geodesic_transfer.benchmarks.retarget import run

threads = tuple(int(n) for n in sys.argv[1:]) or (1,)
print(json.dumps(run(threads=threads), indent=2))
