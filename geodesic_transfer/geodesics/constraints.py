"""What a path must satisfy, independent of the metric used to find it.

A :class:`Constraints` is a list of named checks, each mapping configurations q (M, d) to
exact signed distances (M, R) (joint-limit margins in rad, task-space distances in m);
a configuration satisfies the constraints when every distance is > 0. They are collected
from a metric's own region terms (:func:`constraints_from_metric`) or built for scoring
(joint limits + collision providers), so an M-only path can be checked against the same
regions as a barrier path.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import torch

from geodesic_transfer.metrics.base import Metric, SumMetric
from geodesic_transfer.metrics.joint_limits import JointLimitMetric
from geodesic_transfer.metrics.regions import RegionAvoidingMetric

DistanceFn = Callable[[torch.Tensor], torch.Tensor]


@dataclass(frozen=True)
class Check:
    kind: str  # "joint_limits", "self", "obstacle", "configuration", ...
    distances: DistanceFn  # q (M, d) -> (M, R) exact signed distances
    cost: float = 1.0  # relative cost of one evaluation (cheap checks run first in all_clear)


@dataclass(frozen=True)
class Constraints:
    checks: tuple[Check, ...] = field(default_factory=tuple)

    @staticmethod
    def joint_limits(lower: torch.Tensor, upper: torch.Tensor) -> Check:
        lower = torch.as_tensor(lower, dtype=torch.float64)
        upper = torch.as_tensor(upper, dtype=torch.float64)
        return Check("joint_limits", lambda q: torch.cat([q - lower.to(q), upper.to(q) - q], -1))

    def __add__(self, other: Constraints) -> Constraints:
        return Constraints(self.checks + other.checks)

    @property
    def kinds(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(c.kind for c in self.checks))

    def clearances(self, q: torch.Tensor) -> dict[str, torch.Tensor]:
        """Smallest distance per kind, (M,) each (inf for a kind without regions)."""
        out: dict[str, torch.Tensor] = {}
        for check in self.checks:
            d = check.distances(q)
            m = d.min(-1).values if d.shape[-1] else torch.full(q.shape[:1], float("inf"), dtype=q.dtype)
            out[check.kind] = torch.minimum(out[check.kind], m) if check.kind in out else m
        return out

    def all_clear(self, q: torch.Tensor, margin: float) -> torch.Tensor:
        """Whether every distance of every configuration of a group exceeds ``margin``, for
        groups q (n, N, d) -> (n,) bool. Cheap checks run first, and a group that already
        fails one is not evaluated by the others (a rejected line-search step costs little)."""
        n, N, d = q.shape
        ok = torch.ones(n, dtype=torch.bool, device=q.device)
        for check in sorted(self.checks, key=lambda c: c.cost):
            todo = torch.nonzero(ok).flatten()
            if len(todo) == 0:
                break
            dist = check.distances(q[todo].reshape(-1, d))
            if dist.shape[-1]:
                ok[todo] = (dist.reshape(len(todo), -1) > margin).all(-1)
        return ok

    def clearance(self, q: torch.Tensor) -> torch.Tensor:
        """Smallest distance over all checks, (M,); +inf without checks."""
        values = list(self.clearances(q).values())
        if not values:
            return torch.full(q.shape[:1], float("inf"), dtype=q.dtype, device=q.device)
        return torch.stack(values, 0).min(0).values


def constraints_from_metric(metric: Metric, strict_only: bool = False) -> Constraints:
    """The regions that a metric's own barrier terms avoid, as exact checks.

    ``strict_only``: keep only terms whose barrier tends to infinity at the boundary (the
    ones that promise avoidance); soft (exponential) terms are then left out.
    """
    terms = metric.terms if isinstance(metric, SumMetric) else (metric,)
    checks = []
    for term in terms:
        barrier = getattr(term, "barrier", None)
        if strict_only and not getattr(barrier, "is_strict", False):
            continue
        if isinstance(term, JointLimitMetric):
            checks.append(Check("joint_limits", lambda q, t=term: t.margins(q).flatten(-2), cost=0.0))
        elif isinstance(term, RegionAvoidingMetric):
            regions = getattr(getattr(term, "provider", None), "num_regions", 1)
            checks.append(Check(term.kind, lambda q, t=term: t.region_distances(q), cost=float(regions)))
    return Constraints(tuple(checks))
