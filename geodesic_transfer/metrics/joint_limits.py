"""Joint-limit avoiding metric: one barrier per joint and side (paper Eq. 13, G_j).

    G_joint(q) = diag_i( b(q_i - lower_i) + b(upper_i - q_i) )

This is the rank-one region metric b(|v|) u u^T of each limit, whose direction u = e_i is a
coordinate axis, so the basis change is the identity and the sum is diagonal. Measured
relative to a base metric M (``relative_to``, see :mod:`geodesic_transfer.metrics.regions`),
each axis is scaled by M's effective inertia along it:

    G_joint(q) = diag_i( (b(q_i - lower_i) + b(upper_i - q_i)) / (M(q)^-1)_ii ),

so the barrier is dimensionless and G_joint <= (sum_i b_i) M.
"""

from __future__ import annotations

import torch

from geodesic_transfer.errors import MetricError
from geodesic_transfer.metrics.barrier_base import Barrier
from geodesic_transfer.metrics.base import Metric, RegionCheck, floating_point
from geodesic_transfer.metrics.regions import check_relative_to


class JointLimitMetric(Metric):
    """Diagonal barrier metric keeping q inside [lower, upper] (rad or m), lower and upper (d,):

        G(q) = diag_j( b(q_j - lower_j) + b(upper_j - q_j) ),   q (B, d) -> (B, d, d)

    (each entry divided by (M^-1)_jj with ``relative_to`` = M, a dimensionless barrier).

    ``floor``: distance below which strict barriers use their finite Taylor extension
    (see :mod:`geodesic_transfer.metrics.barrier_base`), so solvers can start beyond a limit.
    It takes precedence over the barrier's own ``floor`` field; None uses the barrier's
    (its ``d_floor``: that field, else 1e-6 x its length scale).
    """

    def __init__(
        self,
        lower: torch.Tensor,
        upper: torch.Tensor,
        barrier: Barrier,
        floor: float | None = None,
        relative_to: Metric | None = None,
    ):
        lower = torch.as_tensor(lower, dtype=torch.float64).flatten()
        upper = torch.as_tensor(upper, dtype=torch.float64).flatten()
        if lower.shape != upper.shape or not bool((lower < upper).all()):
            raise MetricError("joint limits need lower < upper for every joint, same lengths.")
        self.lower, self.upper = lower, upper
        self.dof = lower.numel()
        self.barrier = barrier
        self.floor = floor
        check_relative_to(relative_to, self.dof)
        self.relative_to = relative_to

    def margins(self, q: torch.Tensor) -> torch.Tensor:
        """Distances to the limits (B, d, 2): (q - lower, upper - q); negative beyond a limit."""
        floating_point(q)
        lo = self.lower.to(q)
        hi = self.upper.to(q)
        return torch.stack([q - lo, hi - q], dim=-1)

    def region_checks(self, strict_only: bool = False) -> tuple[RegionCheck, ...]:
        """The 2 d limit margins (rad or m), a check of kind "joint_limits" that costs nothing."""
        if strict_only and not self.barrier.is_strict:
            return ()
        return (RegionCheck("joint_limits", lambda q: self.margins(q).flatten(-2), cost=0.0),)

    def metric_tensor(self, q: torch.Tensor) -> torch.Tensor:
        b = self.barrier.evaluate_clamped(self.margins(q), self.floor).sum(-1)
        if self.relative_to is not None:
            b = b / self.relative_to.inverse_diagonal(q)
        return torch.diag_embed(b)

    def __repr__(self) -> str:
        extra = "" if self.relative_to is None else ", relative to M"
        return f"JointLimitMetric({self.barrier}{extra})"
