"""Task-space regions (self-collision, obstacles) pulled back to joint space (Sec. IV-D).

A distance provider gives, per configuration and region r, the signed distance d_r, the
closest point on the robot (link a_r, point in that link's frame) and the unit normal n_r
from the robot point towards the region; a region point that moves with the robot (the
other link of a self-collision pair) is given as (link b_r, local point) as well, with
link -1 for points fixed in the base frame. With J_r = J_a - J_b the Jacobian of the
relative position, the joint-space direction is

* ``pinv`` (paper Eq. 12):  w_r = J_r^+ n_r   (damped: J^T (J J^T + mu^2 I)^-1 n);
* ``gradient``:             w_r = J_r^T n_r   = -grad_q d_r, the exact first-order change of
  the distance, d' = -(J_r^T n_r) . qd.

Either way the metric term is b(d_r) u_r u_r^T (rank one, unit u_r) unless another form is
chosen. The barrier is evaluated at the task-space distance d_r itself (the paper writes
b(|v|) with v = J^+ v_x; |v| is not a distance and changes with the posture, while d_r is
what must stay positive; both vanish together).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import torch

from geodesic_transfer.errors import MetricError
from geodesic_transfer.metrics.barrier_base import Barrier
from geodesic_transfer.metrics.regions import AGGREGATIONS, RegionAvoidingMetric, RegionGeometry, aggregate_softmin
from geodesic_transfer.robot.kinematics_cache import shared_kinematics

DIRECTIONS = ("pinv", "gradient")


@dataclass(frozen=True)
class RegionDistances:
    """What a distance provider returns for q (B, d) and R regions.

    distance (B, R) m, signed (negative inside); normal (B, R, 3) unit, from the robot point
    towards the region, in the base frame; link_a (R,) link indices of the robot points with
    point_a (B, R, 3) in those link frames; link_b (R,) (-1: base-fixed) and point_b (B, R, 3)
    for the region side.
    """

    distance: torch.Tensor
    normal: torch.Tensor
    link_a: torch.Tensor
    point_a: torch.Tensor | None
    link_b: torch.Tensor
    point_b: torch.Tensor | None
    position_a: torch.Tensor | None = None  # (B, R, 3) base-frame robot points, when known
    position_b: torch.Tensor | None = None  # (B, R, 3) base-frame region points, when known

    def select(self, regions: torch.Tensor) -> RegionDistances:
        """The same for the regions ``regions`` (indices) only."""
        cut = lambda t: None if t is None else t.index_select(1, regions)  # noqa: E731
        return RegionDistances(
            self.distance.index_select(1, regions),
            self.normal.index_select(1, regions),
            self.link_a[regions],
            cut(self.point_a),
            self.link_b[regions],
            cut(self.point_b),
            cut(self.position_a),
            cut(self.position_b),
        )


class DistanceProvider(Protocol):
    """Computes :class:`RegionDistances` for a batch of configurations of one arm.

    Optional, used when present: ``witnesses(q, frames)`` (the same with base-frame
    ``position_a``/``position_b`` instead of link-frame points; what the metric needs),
    ``signed_distances(q)`` (distances only, for checks) and ``distances_of(q, regions)``
    (the distance (M,) of region regions[m] at q[m] only, for the line-search guard).
    """

    kind: str  # "self", "obstacle", ...
    num_regions: int

    def distances(self, q: torch.Tensor) -> RegionDistances: ...


def signed_distances(provider: DistanceProvider, q: torch.Tensor) -> torch.Tensor:
    """Signed distances (B, R) of a provider: its distance-only query where it has one."""
    fast = getattr(provider, "signed_distances", None)
    return fast(q) if fast is not None else provider.distances(q).distance


def base_positions(arm, q: torch.Tensor, result: RegionDistances) -> tuple[torch.Tensor, torch.Tensor]:
    """Base-frame positions (B, R, 3) of the robot points and the region points."""
    if result.position_a is not None and result.position_b is not None:
        return result.position_a, result.position_b
    x_a = arm.point_positions(q, result.link_a, result.point_a)
    moving = torch.nonzero(result.link_b >= 0).flatten()
    x_b = result.point_b
    if x_b is None:
        raise MetricError("a distance provider's RegionDistances needs point_b, or both position_a and position_b.")
    if len(moving):
        x_b = x_b.index_copy(1, moving, arm.point_positions(q, result.link_b[moving], x_b[:, moving]))
    return x_a, x_b


def relative_jacobian_rows(arm, frames, result: RegionDistances, x_a: torch.Tensor, x_b: torch.Tensor):
    """The three rows (B, R, d) each of J_r = J_a(x_a) - J_b(x_b), from the joint axes alone.

    With lo = min(anchor_a, anchor_b), hi = max(...) (anchor -1 for base-fixed points),
    column k of J_r is  z_k x (x_a - x_b)  for k <= lo (both points move with joint k) and
    s (z_k x x_t - C_k)  for lo < k <= hi, where x_t is the point on the longer chain and
    s = +1 if that is the robot point, -1 otherwise (:meth:`KinematicChain.jacobian_columns`
    gives z_k and C_k). The (B, R, 3, d) Jacobian is never stacked.
    """
    Z, C = arm.jacobian_columns(frames)  # (B, d, 3)
    anchors = arm._anchor.to(x_a.device)
    anchor_a = anchors[result.link_a]
    anchor_b = torch.where(result.link_b >= 0, anchors[result.link_b.clamp(min=0)], -1)
    if getattr(arm, "branched", False):
        return _branched_rows(arm, Z, C, anchor_a, anchor_b, x_a, x_b)
    lo, hi = torch.minimum(anchor_a, anchor_b), torch.maximum(anchor_a, anchor_b)
    robot_longer = anchor_a >= anchor_b
    joints = torch.arange(arm.dof, device=x_a.device)
    m_lo = (joints <= lo[:, None]).to(x_a.dtype)  # (R, d)
    m_tail = ((joints > lo[:, None]) & (joints <= hi[:, None])).to(x_a.dtype)
    m_tail = m_tail * torch.where(robot_longer, 1.0, -1.0).to(x_a.dtype)[:, None]  # s included
    # components by unbind, not one select each: one backward node instead of three that
    # each pad their gradient with zeros (the same values)
    delta = (x_a - x_b).unbind(-1)
    x_t = torch.where(robot_longer[None, :, None], x_a, x_b).unbind(-1)
    V = [delta[i][..., None] * m_lo + x_t[i][..., None] * m_tail for i in range(3)]  # (B, R, d)
    z = [v[:, None] for v in Z.unbind(-1)]  # (B, 1, d)
    c = [v[:, None] for v in C.unbind(-1)]
    return (
        z[1] * V[2] - z[2] * V[1] - m_tail * c[0],
        z[2] * V[0] - z[0] * V[2] - m_tail * c[1],
        z[0] * V[1] - z[1] * V[0] - m_tail * c[2],
    )


def _branched_rows(arm, Z, C, anchor_a, anchor_b, x_a, x_b):
    """The rows of J_r = J_a - J_b for a joint tree with branches (both arms of a robot):
    column k is  m_a,k (z_k x x_a - C_k) - m_b,k (z_k x x_b - C_k)  with m_a,k = 1 where joint
    k moves the robot point (``arm.joint_mask``), m_b,k where it moves the region point; for a
    pair on the two arms the columns of each arm hold that arm's point only (both move)."""
    m_a = arm.joint_mask(anchor_a).to(x_a.dtype)  # (R, d)
    m_b = arm.joint_mask(anchor_b).to(x_a.dtype)
    m_diff = m_a - m_b
    xa, xb = x_a.unbind(-1), x_b.unbind(-1)
    V = [xa[i][..., None] * m_a - xb[i][..., None] * m_b for i in range(3)]  # (B, R, d)
    z = [v[:, None] for v in Z.unbind(-1)]  # (B, 1, d)
    c = [v[:, None] for v in C.unbind(-1)]
    return (
        z[1] * V[2] - z[2] * V[1] - m_diff * c[0],
        z[2] * V[0] - z[0] * V[2] - m_diff * c[1],
        z[0] * V[1] - z[1] * V[0] - m_diff * c[2],
    )


def transpose_times(rows, v: torch.Tensor) -> torch.Tensor:
    """J^T v (..., d) for J given by its three rows (..., d) and v (..., 3)."""
    v0, v1, v2 = v.unbind(-1)
    return rows[0] * v0[..., None] + rows[1] * v1[..., None] + rows[2] * v2[..., None]


def relative_jacobians(arm, q: torch.Tensor, result: RegionDistances, frames=None) -> torch.Tensor:
    """J_a - J_b (B, R, 3, d) of the closest robot point relative to the region point."""
    frames = frames or arm.joint_frames(q)
    x_a, x_b = base_positions(arm, q, result)
    return torch.stack(relative_jacobian_rows(arm, frames, result, x_a, x_b), -2)


def _solve_spd3(rows, mu2: float, b: torch.Tensor) -> torch.Tensor:
    """y = (J J^T + mu2 I)^-1 b for batches of J given by its rows (..., d) each, by the
    adjugate of the symmetric 3x3 matrix (element-wise products: much faster than tiny
    batched matmuls)."""
    r0, r1, r2 = rows
    a, b_, c = (r0 * r0).sum(-1) + mu2, (r0 * r1).sum(-1), (r0 * r2).sum(-1)
    d, e, f = (r1 * r1).sum(-1) + mu2, (r1 * r2).sum(-1), (r2 * r2).sum(-1) + mu2
    c00, c01, c02 = d * f - e * e, c * e - b_ * f, b_ * e - c * d
    c11, c12, c22 = a * f - c * c, b_ * c - a * e, a * d - b_ * b_
    det = a * c00 + b_ * c01 + c * c02
    b0, b1, b2 = b.unbind(-1)
    x0 = c00 * b0 + c01 * b1 + c02 * b2
    x1 = c01 * b0 + c11 * b1 + c12 * b2
    x2 = c02 * b0 + c12 * b1 + c22 * b2
    return torch.stack([x0, x1, x2], -1) / det[..., None]


def provider_witnesses(provider, q: torch.Tensor, frames) -> RegionDistances:
    """A provider's regions at q, with base-frame points where it can give them."""
    witnesses = getattr(provider, "witnesses", None)
    return witnesses(q, frames) if witnesses is not None else provider.distances(q)


def active_witnesses(provider, q: torch.Tensor, frames, below: float) -> RegionDistances:
    """The regions of a provider with a distance < ``below`` at some configuration of q (the
    active set of a barrier with support ``below``: every other region's term is exactly
    zero with a zero gradient), with base-frame points where the provider can give them.
    The set is chosen from the distances alone (no gradient); the provider's
    ``witnesses_of`` then evaluates those regions only, else all are evaluated and cut."""
    fast = getattr(provider, "witnesses_of", None)
    if fast is None:
        result = provider_witnesses(provider, q, frames)
        return result.select(torch.nonzero((result.distance.detach() < below).any(0)).flatten())
    with torch.no_grad():
        distance = provider.signed_distances(q, frames)
    return fast(q, frames, torch.nonzero((distance < below).any(0)).flatten())


def distance_gradients(arm, q: torch.Tensor, frames, result: RegionDistances) -> torch.Tensor:
    """grad_q d_r = -J_r^T n_r (B, R, d) of the regions of ``result`` (J_r from the rows of
    :func:`relative_jacobian_rows`)."""
    x_a, x_b = base_positions(arm, q, result)
    return -transpose_times(relative_jacobian_rows(arm, frames, result, x_a, x_b), result.normal)


def _concatenate(results: list[RegionDistances], q: torch.Tensor, arm) -> RegionDistances:
    """The regions of several providers as one :class:`RegionDistances` (base-frame points)."""
    positions = [base_positions(arm, q, r) for r in results]
    return RegionDistances(
        torch.cat([r.distance for r in results], 1),
        torch.cat([r.normal for r in results], 1),
        torch.cat([r.link_a for r in results]),
        None,
        torch.cat([r.link_b for r in results]),
        None,
        torch.cat([p[0] for p in positions], 1),
        torch.cat([p[1] for p in positions], 1),
    )


class TaskSpaceRegionMetric(RegionAvoidingMetric):
    """Region-avoiding metric of a task-space distance provider, pulled back to joint space.

    For the provider's R regions (distances d_r(q) (B, R), m) G(q) (B, d, d) is, in the
    rank-one form, sum_r b(d_r) u_r u_r^T with u_r the joint-space direction of region r
    (see :mod:`geodesic_transfer.metrics.regions` for the forms and ``relative_to``).
    ``arm``: the :class:`~geodesic_transfer.robot.model.RobotArm` the provider was built for.
    """

    def __init__(
        self,
        arm,
        provider: DistanceProvider,
        barrier: Barrier,
        *,
        direction: str = "pinv",
        form: str = "rank_one",
        floor: float | None = None,
        damping: float = 1e-4,
        aggregation: str = "sum",
        temperature: float = 0.005,
        relative_to=None,
    ):
        if direction not in DIRECTIONS:
            raise MetricError(f"unknown pullback direction '{direction}'; valid are: {', '.join(DIRECTIONS)}")
        if not (isinstance(damping, int | float) and math.isfinite(damping) and damping > 0):
            raise MetricError(f"damping must be a finite number > 0 (m), got {damping!r}.")
        if aggregation not in AGGREGATIONS:
            raise MetricError(f"unknown aggregation '{aggregation}'; valid are: {', '.join(AGGREGATIONS)}")
        if not (isinstance(temperature, int | float) and math.isfinite(temperature) and temperature > 0):
            raise MetricError(f"temperature must be a finite number > 0 (m), got {temperature!r}.")
        if aggregation == "softmin" and form == "pullback":
            raise MetricError(
                "the softmin aggregation needs a direction per region: use form 'rank_one' or 'isotropic'."
            )
        super().__init__(arm.dof, barrier, form, floor, relative_to)
        self.aggregation = aggregation
        self.temperature = float(temperature)
        self.arm = arm
        other = getattr(provider, "arm", None)
        if other is not None and (other.name, other.joint_names) != (arm.name, arm.joint_names):
            raise MetricError(
                f"the distance provider is built for {other.name}, the metric for {arm.name}: its "
                "capsules would be placed by the wrong arm's frames; build the provider with the same arm."
            )
        self.provider = provider
        self.direction = direction
        self.damping = damping
        self.kind = provider.kind

    def region_distances(self, q: torch.Tensor) -> torch.Tensor:
        return signed_distances(self.provider, q)

    @property
    def active_below(self) -> float | None:
        """Distance from which a region's term vanishes exactly (the barrier's support, with the
        sum aggregation), so :meth:`metric_tensor` evaluates the regions nearer than that only;
        None: every region counts."""
        return self.barrier.support if self.aggregation == "sum" else None

    def metric_tensor(self, q: torch.Tensor) -> torch.Tensor:
        return self.summed_metric_tensor([self], q)

    def _witnesses(self, q: torch.Tensor, frames) -> RegionDistances:
        below = self.active_below
        if below is None:
            return provider_witnesses(self.provider, q, frames)
        return active_witnesses(self.provider, q, frames, below)

    def region_geometry(self, q: torch.Tensor) -> RegionGeometry:
        with shared_kinematics():
            frames = self.arm.joint_frames(q)
            result = provider_witnesses(self.provider, q, frames)
            return self._aggregated(self._geometry(q, frames, result), [result.distance.shape[1]])

    def _geometry(self, q: torch.Tensor, frames, result: RegionDistances) -> RegionGeometry:
        x_a, x_b = base_positions(self.arm, q, result)
        rows = relative_jacobian_rows(self.arm, frames, result, x_a, x_b)
        n = result.normal
        y = n if self.direction == "gradient" else _solve_spd3(rows, self.damping**2, n)
        w = transpose_times(rows, y)
        J = torch.stack(rows, -2) if self.form == "pullback" else None
        return RegionGeometry(result.distance, w, J)

    def _aggregated(self, geometry: RegionGeometry, sizes: list[int]) -> RegionGeometry:
        """The geometry as the metric uses it: per region, or one softmin region per provider."""
        if self.aggregation == "sum":
            return geometry
        return aggregate_softmin(geometry, sizes, self.temperature)

    def fusion_key(self):
        """Terms of one arm object with equal barrier, form, direction, damping, floor,
        aggregation and base metric sum to the metric of all their regions together
        (:meth:`summed_metric_tensor`)."""
        return (
            TaskSpaceRegionMetric,
            id(self.arm),
            self.barrier,
            self.form,
            self.direction,
            self.damping,
            self.floor,
            self.aggregation,
            self.temperature,
            id(self.relative_to),
        )

    @staticmethod
    def summed_metric_tensor(terms, q: torch.Tensor) -> torch.Tensor:
        """sum_t G_t(q) of terms with one :meth:`fusion_key`, as ONE region set: the Jacobian
        rows, directions and barrier of all their regions (the providers' results
        concatenated) are computed in one pass instead of one per term (the sum over regions
        is the same; a softmin aggregation stays one region per provider). With a compactly
        supported barrier only the active regions (:func:`active_witnesses`) are evaluated:
        the same sum without its exactly zero terms."""
        first = terms[0]
        with shared_kinematics():
            frames = first.arm.joint_frames(q)
            results = [t._witnesses(q, frames) for t in terms]
            result = _concatenate(results, q, first.arm)
            geometry = first._aggregated(first._geometry(q, frames, result), [r.distance.shape[1] for r in results])
            return first.metric_from_geometry(geometry, q)

    def __repr__(self) -> str:
        extra = "" if self.aggregation == "sum" else f", softmin tau={self.temperature}"
        extra += "" if self.relative_to is None else ", relative to M"
        return f"TaskSpaceRegionMetric({self.provider.kind}, {self.barrier}, {self.form}, {self.direction}{extra})"


class PointSphereProvider:
    """Simple provider: spheres around points fixed on robot links, against world spheres.

    Region r: robot sphere (link_r, point_r, radius_r) against an obstacle sphere
    (center_r in the base frame, obstacle_radius_r); d = |x - c| - radius - obstacle_radius.
    Used to build and test the metric before real collision geometry exists.
    """

    kind = "obstacle"

    def __init__(self, arm, links, points, radii, centers, obstacle_radii):
        self.arm = arm
        self.links = torch.as_tensor([arm.link_index(n) if isinstance(n, str) else n for n in links])
        self.points = torch.as_tensor(points, dtype=torch.float64).reshape(-1, 3)
        self.radii = torch.as_tensor(radii, dtype=torch.float64).reshape(-1)
        self.centers = torch.as_tensor(centers, dtype=torch.float64).reshape(-1, 3)
        self.obstacle_radii = torch.as_tensor(obstacle_radii, dtype=torch.float64).reshape(-1)
        self.num_regions = len(self.links)

    def distances(self, q: torch.Tensor) -> RegionDistances:
        x = self.arm.point_positions(q, self.links, self.points.to(q))  # (B, R, 3)
        offset = self.centers.to(q)[None] - x
        dist_c = torch.sqrt((offset * offset).sum(-1) + 1e-24)
        distance = dist_c - self.radii.to(q) - self.obstacle_radii.to(q)
        B = q.shape[0]
        return RegionDistances(
            distance,
            offset / dist_c[..., None],
            self.links,
            self.points.to(q).expand(B, -1, -1),
            torch.full_like(self.links, -1),
            self.centers.to(q).expand(B, -1, -1),
        )


class PointHalfSpaceProvider:
    """Simple provider: a sphere around a link point against the half-space n.x <= offset."""

    kind = "obstacle"

    def __init__(self, arm, link, point, radius, normal, offset):
        self.arm = arm
        self.links = torch.as_tensor([arm.link_index(link) if isinstance(link, str) else link])
        self.point = torch.as_tensor(point, dtype=torch.float64).reshape(1, 3)
        self.radius = float(radius)
        n = torch.as_tensor(normal, dtype=torch.float64).reshape(3)
        norm = float(torch.linalg.norm(n))
        if not norm > 0:
            raise MetricError("PointHalfSpaceProvider needs a non-zero normal.")
        self.normal = n / norm  # the half-space {n.x <= offset} in unit-normal form
        self.offset = float(offset) / norm
        self.num_regions = 1

    def distances(self, q: torch.Tensor) -> RegionDistances:
        x = self.arm.point_positions(q, self.links, self.point.to(q))  # (B, 1, 3)
        n = self.normal.to(q)
        distance = x @ n - self.offset - self.radius
        B = q.shape[0]
        foot = x - (x @ n - self.offset)[..., None] * n
        return RegionDistances(
            distance,
            (-n).expand(B, 1, 3),
            self.links,
            self.point.to(q).expand(B, 1, 3),
            torch.full_like(self.links, -1),
            foot,
        )
