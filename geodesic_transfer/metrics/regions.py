"""Region-avoiding metric terms built from a barrier of the distance to each region.

For regions r with distance d_r(q) > 0 and a joint-space direction w_r(q) pointing away
from (or towards: the sign does not matter) region r, the forms are

* ``rank_one`` (default, the paper's basis change, Sec. IV-C):
      G_a = sum_r b(d_r) u_r u_r^T,   u_r = w_r / |w_r|
  = B diag(b, 0, ..., 0) B^T with B an orthonormal basis whose first vector is u_r. For a
  flat region it accelerates only along u_r, in proportion to (u_r . qd)^2;
* ``isotropic`` (ablation, Eq. 11 as printed, "no basis change"):  G_a = sum_r b(d_r) I;
* ``pullback`` (ablation, Fig. 4a, task-space regions only):  G_a = sum_r b(d_r) J_r^T J_r.

Measured relative to a base metric M (``relative_to``, rank-one form only), each term is
scaled by the effective inertia of M along its direction,

    G_a = sum_r b(d_r) u_r u_r^T / (u_r^T M^-1 u_r),

so b is dimensionless: v^T G_a v <= (sum_r b(d_r)) v^T M v for every v (Cauchy-Schwarz in
M's inner product), and where every b(d_r) <= eps the summed metric lies between M and
(1 + R eps) M. The factor is smooth and bounded between M's smallest and largest
eigenvalue, so a strict barrier stays strict. The term is b(d_r) times M's kinetic energy
of the velocity's component along the M-gradient of d_r.

Aggregation (task-space regions): ``sum`` gives every region its own term; ``softmin``
gives the whole region set one term at the smooth minimum
d_s = -tau log sum_r exp(-d_r / tau) <= min_r d_r, with direction sum_r a_r w_r,
a = softmax(-d / tau): the closest pair dominates, the metric stays smooth where the
closest pair switches, and any d_r -> 0 drives d_s to 0 or below.

Strict barriers are evaluated with their finite extension below ``floor`` so that a solver
can start inside a region; the metric is a Riemannian metric only where every d_r > 0. A
metric's ``floor`` takes precedence over its barrier's own ``floor`` field; None uses the
barrier's (``Barrier.d_floor``: that field, else 1e-6 x the barrier's length scale).
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass

import torch

from geodesic_transfer.errors import MetricError
from geodesic_transfer.metrics.barrier_base import Barrier
from geodesic_transfer.metrics.base import Metric, RegionCheck, floating_point

FORMS = ("rank_one", "isotropic", "pullback")
AGGREGATIONS = ("sum", "softmin")


@dataclass(frozen=True)
class RegionGeometry:
    """Per configuration and region: distance (B, R), joint-space direction (B, R, d) and,
    for task-space regions, the positional Jacobian of the closest point (B, R, 3, d)."""

    distance: torch.Tensor
    direction: torch.Tensor
    jacobian: torch.Tensor | None = None


def safe_normalize(v: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    """v / |v| along the last axis, with a gradient that stays finite at v = 0."""
    norm_sq = (v * v).sum(-1, keepdim=True)
    return v * torch.rsqrt(norm_sq + eps * eps)


class RegionAvoidingMetric(Metric):
    """Base class: subclasses return :class:`RegionGeometry` from :meth:`region_geometry`
    (distances (B, R) and directions (B, R, d) of R regions at q (B, d)); G(q) is (B, d, d)
    in the form of the module docstring."""

    kind = "region"

    def __init__(
        self,
        dof: int,
        barrier: Barrier,
        form: str = "rank_one",
        floor: float | None = None,
        relative_to: Metric | None = None,
    ):
        if form not in FORMS:
            raise MetricError(f"unknown metric form '{form}'; valid forms are: {', '.join(FORMS)}")
        check_relative_to(relative_to, dof, form)
        self.dof = dof
        self.barrier = barrier
        self.form = form
        self.floor = floor
        self.relative_to = relative_to

    @abstractmethod
    def region_geometry(self, q: torch.Tensor) -> RegionGeometry:
        """Distances and directions of every region at q (B, d)."""

    def region_distances(self, q: torch.Tensor) -> torch.Tensor:
        """Exact signed distances d_r(q) (B, R), without directions (cheaper)."""
        return self.region_geometry(q).distance

    def region_checks(self, strict_only: bool = False) -> tuple[RegionCheck, ...]:
        """:meth:`region_distances` as a check of this term's kind; its cost is the number of
        regions of its distance provider (one for a term without), and a provider that can
        evaluate one region alone (``distances_of``) serves the guard's suspects."""
        if strict_only and not self.barrier.is_strict:
            return ()
        provider = getattr(self, "provider", None)
        return (
            RegionCheck(
                self.kind,
                self.region_distances,
                cost=float(getattr(provider, "num_regions", 1)),
                region_distances=getattr(provider, "distances_of", None),
            ),
        )

    def barrier_values(self, q: torch.Tensor) -> torch.Tensor:
        """b(d_r(q)) with the solver extension, (B, R)."""
        return self.barrier.evaluate_clamped(self.region_distances(q), self.floor)

    def metric_tensor(self, q: torch.Tensor) -> torch.Tensor:
        return self.metric_from_geometry(self.region_geometry(q), q)

    def metric_from_geometry(self, geometry: RegionGeometry, q: torch.Tensor) -> torch.Tensor:
        """G_a of regions given by their geometry (any number R of them) at q, in this term's form."""
        b = self.barrier.evaluate_clamped(geometry.distance, self.floor)  # (B, R)
        if self.form == "rank_one":
            u = safe_normalize(geometry.direction)
            if self.relative_to is not None:
                # effective inertia along u_r; a region whose distance does not change to first
                # order (w_r = 0: both witness points on the axes of the joints that move them)
                # has u_r = 0 and a zero term, not 0 / 0
                inertia = self.relative_to.inverse_quadratic(q, u)
                b = torch.where(inertia > 0, b, 0.0) / inertia.clamp_min(1e-300)
            return torch.bmm((u * b[..., None]).transpose(1, 2), u)  # sum_r b_r u_r u_r^T
        if self.form == "isotropic":
            eye = torch.eye(self.dof, dtype=b.dtype, device=b.device)
            return b.sum(-1)[:, None, None] * eye
        if geometry.jacobian is None:
            raise MetricError("the 'pullback' form needs a task-space region with Jacobians.")
        J = geometry.jacobian
        return torch.einsum("br,brxi,brxj->bij", b, J, J)


def check_relative_to(relative_to, dof: int, form: str = "rank_one") -> None:
    """A base metric for dimensionless barriers: a :class:`Metric` of the same dof (e.g.
    :class:`KineticEnergyMetric`), rank-one form only."""
    if relative_to is None:
        return
    if not isinstance(relative_to, Metric) or relative_to.dof != dof:
        raise MetricError(
            f"relative_to must be a Metric of dof {dof} (e.g. KineticEnergyMetric(arm)), got {relative_to!r}."
        )
    if form != "rank_one":
        raise MetricError(f"relative_to applies to the rank_one form only (got form '{form}'); use form='rank_one'.")


def aggregate_softmin(geometry: RegionGeometry, sizes: list[int], temperature: float) -> RegionGeometry:
    """One region per consecutive block of ``sizes`` regions: d_s = -tau logsumexp(-d / tau)
    (B, S) and direction sum_r softmax(-d / tau)_r w_r (B, S, d)."""
    distances, directions = [], []
    for d, w in zip(geometry.distance.split(sizes, 1), geometry.direction.split(sizes, 1), strict=True):
        scaled = -d / temperature
        distances.append(-temperature * torch.logsumexp(scaled, -1))
        directions.append((torch.softmax(scaled, -1)[..., None] * w).sum(1))
    return RegionGeometry(torch.stack(distances, 1), torch.stack(directions, 1))


class ConfigurationSpaceBall(RegionAvoidingMetric):
    """Balls in joint space, |q - c_r| < radius_r (the paper's Fig. 5b disc).

    d_r = |q - c_r| - radius_r,  direction u_r = (q - c_r) / |q - c_r|.
    """

    kind = "configuration"

    def __init__(
        self,
        centers: torch.Tensor,
        radii: torch.Tensor,
        barrier: Barrier,
        form: str = "rank_one",
        floor: float | None = None,
        relative_to: Metric | None = None,
    ):
        centers = torch.as_tensor(centers, dtype=torch.float64)
        centers = centers[None] if centers.dim() == 1 else centers
        radii = torch.as_tensor(radii, dtype=torch.float64).reshape(-1)
        if radii.numel() != centers.shape[0] or bool((radii <= 0).any()):
            raise MetricError("ConfigurationSpaceBall needs one positive radius per center.")
        if form == "pullback":
            raise MetricError("the 'pullback' form applies to task-space regions only.")
        super().__init__(centers.shape[1], barrier, form, floor, relative_to)
        self.centers, self.radii = centers, radii

    def region_geometry(self, q: torch.Tensor) -> RegionGeometry:
        floating_point(q)
        offset = q[:, None, :] - self.centers.to(q)[None]  # (B, R, d)
        distance = torch.sqrt((offset * offset).sum(-1) + 1e-24) - self.radii.to(q)
        return RegionGeometry(distance, offset)

    def __repr__(self) -> str:
        return f"ConfigurationSpaceBall(R={len(self.radii)}, {self.barrier}, {self.form})"


class ConfigurationSpaceHalfSpace(RegionAvoidingMetric):
    """A flat region in joint space, {q : n . q <= offset} (the paper's Fig. 3 setting).

    d = n . q - offset,  direction u = n (unit).
    """

    kind = "configuration"

    def __init__(
        self,
        normal: torch.Tensor,
        offset: float,
        barrier: Barrier,
        form: str = "rank_one",
        floor: float | None = None,
        relative_to: Metric | None = None,
    ):
        normal = torch.as_tensor(normal, dtype=torch.float64).flatten()
        norm = torch.linalg.norm(normal)
        if norm <= 0:
            raise MetricError("ConfigurationSpaceHalfSpace needs a non-zero normal.")
        if form == "pullback":
            raise MetricError("the 'pullback' form applies to task-space regions only.")
        super().__init__(normal.numel(), barrier, form, floor, relative_to)
        self.normal = normal / norm  # the region {n.q <= offset} in unit-normal form
        self.offset = float(offset) / float(norm)

    def region_geometry(self, q: torch.Tensor) -> RegionGeometry:
        floating_point(q)
        n = self.normal.to(q)
        distance = (q @ n - self.offset)[:, None]
        return RegionGeometry(distance, n.expand(q.shape[0], 1, -1))
