"""Process-wide runtime settings.

torch's intra-op threads: the tensors of this library are small (8 joints, tens of samples),
and on the 2-core machines we measured one thread 5-10x faster than two as soon as anything
else runs (OpenMP threads spin against each other). ``GEODESIC_TRANSFER_THREADS`` overrides.
"""

from __future__ import annotations

import os

import torch


def configure_threads(default: int = 1) -> int:
    """Set torch's intra-op thread count from ``GEODESIC_TRANSFER_THREADS`` (default 1)."""
    value = os.environ.get("GEODESIC_TRANSFER_THREADS", str(default))
    try:
        threads = max(1, int(value))
    except ValueError:
        threads = default
    torch.set_num_threads(threads)
    return threads
