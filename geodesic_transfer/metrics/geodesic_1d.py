"""The 1-D geodesic equation of the metric m + b(q) (paper Eq. (9)): the worked example of Section IV-A.

One coordinate q is the distance to a region at q = 0, the metric is the constant m plus a
barrier b(q) (:mod:`geodesic_transfer.metrics.barriers`), and the geodesic acceleration is
qdd = -1/2 b'(q) / (m + b(q)) qd^2. It is where the paper's closed forms per barrier are checked,
and shows e.g. the logarithmic barrier's blow-up where m + b(q) = 0.
"""

from __future__ import annotations

import torch

from geodesic_transfer.errors import MetricError
from geodesic_transfer.metrics.barrier_base import Barrier, as_float_tensor, positive_float

__all__ = ["geodesic_acceleration_1d"]


def geodesic_acceleration_1d(
    barrier: Barrier,
    q: torch.Tensor,
    qd: torch.Tensor,
    m: float | torch.Tensor = 1.0,
    *,
    clamped: bool = False,
) -> torch.Tensor:
    """qdd = -Gamma qd^2 with Gamma = 1/2 b'(q) / (m + b(q)) (paper Eq. (9), region at q_a = 0).

    ``q`` is the distance to the region (d = q); ``m`` the constant 1-D metric (the paper uses
    m = 1). Tensors broadcast. With ``clamped=False`` (default) a strict barrier needs q > 0 and the
    exact barrier is used; ``clamped=True`` uses the floor extension (finite for every q).

    Exact results for m = 1 (the paper's printed forms, checked in the tests):
    exp: q / ((lam^2/sigma) exp(q^2/lam^2) + lam^2) qd^2 (as printed); log: sigma /
    (2 (q - sigma q log q)) qd^2 (as printed); inv: sigma / (2 q (q + sigma)) qd^2, whose limit
    for q -> 0 (or sigma -> inf) is the printed qd^2 / (2 q).
    """
    if not isinstance(barrier, Barrier):
        raise MetricError(
            f"geodesic_acceleration_1d: 'barrier' must be a Barrier, got {type(barrier).__name__}; "
            "build one with make_barrier(kind, ...)."
        )
    q = as_float_tensor(q, "q")
    qd = as_float_tensor(qd, "qd")
    if isinstance(m, torch.Tensor):
        m_val: float | torch.Tensor = m
    else:
        m_val = positive_float("geodesic_acceleration_1d", "m", m)
    if clamped:
        b, db = barrier.evaluate_clamped(q), barrier.derivative_clamped(q)
    else:
        if barrier.is_strict and bool((q <= 0).any()):
            raise MetricError(
                f"geodesic_acceleration_1d: the {barrier.name!r} barrier is only defined for "
                f"q > 0, got min(q) = {float(q.min()):g}; pass q > 0, or clamped=True to use "
                "the floor extension inside the region."
            )
        b, db = barrier(q), barrier.derivative(q)
    return -0.5 * db / (m_val + b) * qd**2
