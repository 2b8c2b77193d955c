"""What a path must satisfy, independent of the metric used to find it.

A :class:`Constraints` is a list of named checks
(:class:`~geodesic_transfer.metrics.base.RegionCheck`), each mapping configurations q (M, d) to
exact signed distances (M, R) (joint-limit margins in rad, task-space distances in m);
a configuration satisfies the constraints when every distance is > 0. They are collected
from a metric's own region terms (:func:`constraints_from_metric`) or built for scoring
(joint limits + collision providers), so an M-only path can be checked against the same
regions as a barrier path.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from geodesic_transfer.metrics.base import Metric, RegionCheck
from geodesic_transfer.robot.kinematics_cache import shared_kinematics


@dataclass(frozen=True)
class Constraints:
    checks: tuple[RegionCheck, ...] = field(default_factory=tuple)

    @staticmethod
    def joint_limits(lower: torch.Tensor, upper: torch.Tensor) -> RegionCheck:
        lower = torch.as_tensor(lower, dtype=torch.float64)
        upper = torch.as_tensor(upper, dtype=torch.float64)
        return RegionCheck("joint_limits", lambda q: torch.cat([q - lower.to(q), upper.to(q) - q], -1))

    def __add__(self, other: Constraints) -> Constraints:
        return Constraints(self.checks + other.checks)

    @property
    def kinds(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(c.kind for c in self.checks))

    def clearances(self, q: torch.Tensor) -> dict[str, torch.Tensor]:
        """Smallest distance per kind, (M,) each (inf for a kind without regions)."""
        out: dict[str, torch.Tensor] = {}
        with shared_kinematics():  # the checks share one FK pass (and region evaluation)
            distances = [check.distances(q) for check in self.checks]
        for check, d in zip(self.checks, distances, strict=True):
            m = (
                d.min(-1).values
                if d.shape[-1]
                else torch.full(q.shape[:1], float("inf"), dtype=q.dtype, device=q.device)
            )
            out[check.kind] = torch.minimum(out[check.kind], m) if check.kind in out else m
        return out

    def all_clear(self, q: torch.Tensor, margin: float) -> torch.Tensor:
        """Whether every distance of every configuration of a group exceeds ``margin``, for
        groups q (n, N, d) -> (n,) bool (see :meth:`violation`)."""
        return self.violation(q, margin)[0] < 0

    def violation(
        self, q: torch.Tensor, margin: float, suspects=None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """For groups q (n, N, d): per group (sample, check, region) (n,) each, a
        configuration with a distance <= ``margin`` or NaN (the smallest distance of the first
        check that fails, and its region; checks numbered in the order of ``self.checks``), or
        -1 where every distance exceeds it.

        Cheap checks run first, and a group that fails one is not evaluated by the others.
        ``suspects``, a (sample, check, region) triple as returned (-1: none), names one
        distance per group to try first: a group whose suspect fails is refused after
        evaluating just that region at that configuration. The line-search guard passes the
        last refusal, which usually still fails after the step is halved. Only the suspects
        of checks more expensive than the cheapest are tried (the cheapest runs on
        everything first anyway). The answer (clear or not) does not depend on the suspects,
        up to rounding: a suspect's region is evaluated alone, which can round its distance
        differently in the last bit (~1e-16 m), so only a distance that close to ``margin``
        could be judged otherwise."""
        n, N, d = q.shape
        sample = torch.full((n,), -1, dtype=torch.long, device=q.device)
        check_of, region_of = torch.full_like(sample, -1), torch.full_like(sample, -1)
        if suspects is not None:
            s_sample, s_check, s_region = suspects
            named = torch.nonzero(s_sample >= 0).flatten()
            if len(named):
                at = q[named, s_sample[named]].unsqueeze(1)
                bad = named[self.suspect_refusals(at, margin, s_check[named], s_region[named])[:, 0]]
                sample[bad], check_of[bad], region_of[bad] = s_sample[bad], s_check[bad], s_region[bad]
        flat = None
        with shared_kinematics():  # checks given the same tensor share one FK pass
            for i in self._cost_order():
                todo = torch.nonzero(sample < 0).flatten()
                if len(todo) == 0:
                    break
                if flat is None or len(flat) != len(todo) * N:
                    flat = q[todo].reshape(-1, d)
                dist = self.checks[i].distances(flat)
                if dist.shape[-1]:
                    # a NaN distance fails (as in (dist > margin).all()) and counts as the worst
                    dist = dist.reshape(len(todo), N, -1).nan_to_num(nan=-torch.inf)
                    value, region = dist.min(-1)
                    value, worst = value.min(-1)
                    failed = ~(value > margin)
                    if bool(failed.any()):  # (most guard passes fail nothing: no bookkeeping)
                        rows = todo[failed]
                        sample[rows], check_of[rows] = worst[failed], i
                        region_of[rows] = region[failed, worst[failed]]
        return sample, check_of, region_of

    def _cost_order(self) -> list[int]:
        return sorted(range(len(self.checks)), key=lambda i: self.checks[i].cost)

    def suspect_refusals(
        self, q: torch.Tensor, margin: float, check: torch.Tensor, region: torch.Tensor, cheapest: bool = False
    ) -> torch.Tensor:
        """Whether suspects refuse, (n, J) bool, for n suspects (check, region) (n,) each at
        J configurations q (n, J, d): region ``region[i]`` of check ``check[i]`` has a
        distance <= ``margin`` (or NaN) at q[i, j]. A configuration refused here is refused by
        :meth:`violation` too. Suspects of the cheapest check never refuse unless
        ``cheapest`` (:meth:`violation` runs that check on everything first anyway; the line
        search, which skips the trial steps its suspect refuses, asks with ``cheapest``)."""
        n, J, d = q.shape
        refused = torch.zeros(n, J, dtype=torch.bool, device=q.device)
        for i in self._cost_order()[0 if cheapest else 1 :]:
            named = torch.nonzero(check == i).flatten()
            if len(named) == 0:
                continue
            dist = self.checks[i].distances_of(q[named].reshape(-1, d), region[named].repeat_interleave(J))
            refused[named] = (~(dist > margin)).reshape(len(named), J)  # NaN fails
        return refused

    def first_inside(self, q: torch.Tensor) -> tuple[str, list[int], float] | None:
        """The first kind with configurations of q (M, d) inside its regions (distance <= 0):
        (kind, those configurations' indices, the first one's distance); None if all clear."""
        for kind, clearance in self.clearances(q).items():
            inside = torch.nonzero(clearance <= 0).flatten().tolist()
            if inside:
                return kind, inside, float(clearance[inside[0]])
        return None

    def clearance(self, q: torch.Tensor) -> torch.Tensor:
        """Smallest distance over all checks, (M,); +inf without checks."""
        values = list(self.clearances(q).values())
        if not values:
            return torch.full(q.shape[:1], float("inf"), dtype=q.dtype, device=q.device)
        return torch.stack(values, 0).min(0).values


def constraints_from_metric(metric: Metric, strict_only: bool = False) -> Constraints:
    """The regions that a metric's own barrier terms avoid (:meth:`Metric.region_checks`),
    as exact checks.

    ``strict_only``: keep only terms whose barrier tends to infinity at the boundary (the
    ones that promise avoidance); soft (exponential) terms are then left out.
    """
    return Constraints(metric.region_checks(strict_only))
