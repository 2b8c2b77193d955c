"""Geodesics per second of the table scene's default strict variant (with its M start) on a
GPU, at batch sizes 256 to 4096: ``python scripts/gpu_throughput.py [device]``. Prints JSON;
falls back to the CPU (and smaller batches) where no CUDA device is present."""

import json
import sys

import torch

from geodesic_transfer.benchmarks.speed import throughput
from geodesic_transfer.runtime import configure_threads

if __name__ == "__main__":
    configure_threads(1)
    device = sys.argv[1] if len(sys.argv) > 1 else ("cuda" if torch.cuda.is_available() else "cpu")
    batches = (256, 1024, 4096) if torch.device(device).type == "cuda" else (1, 16)
    print(json.dumps({"device": device, "throughput": throughput(batches, device=device)}, indent=1))
