"""Region terms measured relative to M and the softmin aggregation: far field, gradients,
the 1-D analysis and strict avoidance on a 2-DoF arm."""

import pytest
import torch

from geodesic_transfer.errors import MetricError
from geodesic_transfer.geodesics.bvp import SolverSettings, solve_geodesic
from geodesic_transfer.metrics import (
    EuclideanMetric,
    JointLimitMetric,
    KineticEnergyMetric,
    TaskSpaceRegionMetric,
    make_barrier,
)
from geodesic_transfer.metrics.geodesic_1d import geodesic_acceleration_1d
from geodesic_transfer.metrics.regions import ConfigurationSpaceHalfSpace, RegionGeometry, aggregate_softmin
from geodesic_transfer.metrics.task_space import PointSphereProvider, signed_distances
from geodesic_transfer.robot import load_robot
from geodesic_transfer.robot.kinematics_cache import shared_kinematics
from geodesic_transfer.robot.planar import planar_arm

DT = torch.float64


@pytest.fixture(scope="module")
def armar():
    return load_robot("armar6", "right")


def _random_q(arm, n, seed):
    g = torch.Generator().manual_seed(seed)
    lo, hi = arm.lower, arm.upper
    return lo + (hi - lo) * (0.15 + 0.7 * torch.rand(n, arm.dof, generator=g, dtype=DT))


def _spheres(arm, centers, radius=0.05, obstacle_radius=0.05):
    """Spheres on the hand and forearm against base-fixed spheres at ``centers`` (S, 3)."""
    links = [arm.end_link, arm.joints[-3].child]
    S = len(centers)
    return PointSphereProvider(
        arm,
        links * S,
        torch.zeros(2 * S, 3),
        [radius] * (2 * S),
        torch.as_tensor(centers, dtype=DT).repeat_interleave(2, 0),
        [obstacle_radius] * (2 * S),
    )


def test_inverse_quadratic_and_diagonal_match_the_dense_inverse(armar):
    M = KineticEnergyMetric(armar)
    q = _random_q(armar, 5, 0)
    u = torch.randn(5, 7, armar.dof, dtype=DT, generator=torch.Generator().manual_seed(1))
    inverse = torch.linalg.inv(armar.mass_matrix(q))
    expected = torch.einsum("bri,bij,brj->br", u, inverse, u)
    assert torch.allclose(M.inverse_quadratic(q, u), expected, rtol=1e-10, atol=0)
    assert torch.allclose(M.inverse_diagonal(q), torch.diagonal(inverse, dim1=-2, dim2=-1), rtol=1e-10, atol=0)
    with shared_kinematics():  # memoised for the same q: one M and one factor per evaluation
        assert M.metric_tensor(q) is M.metric_tensor(q)
        assert M.cholesky(q) is M.cholesky(q)
    assert M.metric_tensor(q) is not M.metric_tensor(q)


@pytest.mark.parametrize("aggregation", ["sum", "softmin"])
def test_compact_relative_terms_equal_m_where_every_region_is_beyond_d0(armar, aggregation):
    """Far field: with a compact barrier and every distance >= d0 the metric IS M."""
    M = KineticEnergyMetric(armar)
    barrier = make_barrier("compact", sigma=1.0, d0=0.1)
    far = _spheres(armar, [[3.0, 3.0, 3.0], [-3.0, 2.0, 0.5]])
    G = (
        M
        + JointLimitMetric(armar.lower, armar.upper, make_barrier("compact", sigma=1.0, d0=0.1), relative_to=M)
        + TaskSpaceRegionMetric(armar, far, barrier, aggregation=aggregation, relative_to=M)
    )
    q = _random_q(armar, 16, 2)
    margins = torch.stack([q - armar.lower, armar.upper - q], -1)
    inside = (margins >= 0.1).all(-1).all(-1) & (signed_distances(far, q) >= 0.1).all(-1)
    assert inside.sum() >= 1
    assert torch.equal(G(q[inside]), armar.mass_matrix(q[inside]))


def test_relative_terms_are_bounded_by_the_summed_barrier_times_m(armar):
    """v^T (G - M) v <= (sum_r b_r) v^T M v for every v (Cauchy-Schwarz in M's inner product)."""
    M = KineticEnergyMetric(armar)
    barrier = make_barrier("inv", sigma=0.01)
    provider = _spheres(armar, [[0.6, -0.3, 0.9], [0.3, -0.6, 0.5]])
    limits = JointLimitMetric(armar.lower, armar.upper, barrier, relative_to=M)
    regions = TaskSpaceRegionMetric(armar, provider, barrier, relative_to=M)
    q = _random_q(armar, 12, 3)
    v = torch.randn(12, 64, armar.dof, dtype=DT, generator=torch.Generator().manual_seed(4))
    Mq = armar.mass_matrix(q)
    for term, b_sum in (
        (limits, barrier(limits.margins(q)).sum((-1, -2))),
        (regions, barrier(signed_distances(provider, q)).sum(-1)),
    ):
        extra = torch.einsum("bvi,bij,bvj->bv", v, term(q), v)
        kinetic = torch.einsum("bvi,bij,bvj->bv", v, Mq, v)
        assert bool((extra >= -1e-12).all())
        assert bool((extra <= b_sum[:, None] * kinetic * (1 + 1e-9)).all())
        # the bound is attained along M^-1 u: the fraction is the barrier itself, not more
        assert float((extra / (b_sum[:, None] * kinetic)).max()) > 0.05


def test_relative_form_1d_acceleration_is_mass_independent():
    """1-D: G = m (1 + b(q)), so qdd = -(1/2) b' / (1 + b) qd^2 whatever the mass m."""
    barrier = make_barrier("inv", sigma=0.3)
    q = torch.tensor([[0.05], [0.2], [0.7]], dtype=DT)
    qd = torch.tensor([[1.0], [-0.5], [2.0]], dtype=DT)
    expected = geodesic_acceleration_1d(barrier, q[:, 0], qd[:, 0], m=1.0)
    for m in (0.01, 1.0, 40.0):
        base = EuclideanMetric(1, scale=m)
        region = ConfigurationSpaceHalfSpace(torch.ones(1), 0.0, barrier, relative_to=base)
        metric = base + region
        assert torch.allclose(metric(q)[:, 0, 0], m * (1 + barrier(q[:, 0])), rtol=1e-12)
        assert torch.allclose(metric.geodesic_acceleration(q, qd)[:, 0], expected, rtol=1e-9, atol=1e-12)
        assert bool((expected * -torch.sign(barrier.derivative(q[:, 0])) > 0).all())  # pushes away


def test_softmin_distance_and_direction_are_the_smooth_minimum_and_its_gradient(armar):
    """d_s = -tau log sum exp(-d_r / tau) <= min d_r, and with the gradient direction the
    aggregated direction is -grad d_s (finite differences)."""
    provider = _spheres(armar, [[0.6, -0.3, 0.9], [0.3, -0.6, 0.5], [0.5, 0.0, 1.1]])
    metric = TaskSpaceRegionMetric(
        armar, provider, make_barrier("inv", sigma=0.01), direction="gradient", aggregation="softmin", temperature=0.02
    )
    q = _random_q(armar, 3, 5)
    geometry = metric.region_geometry(q)
    d = signed_distances(provider, q)
    assert geometry.distance.shape == (3, 1) and geometry.direction.shape == (3, 1, armar.dof)
    assert bool((geometry.distance[:, 0] <= d.min(-1).values + 1e-15).all())
    assert bool((geometry.distance[:, 0] >= d.min(-1).values - 0.02 * torch.log(torch.tensor(d.shape[1]))).all())

    def smooth_min(x):
        return -0.02 * torch.logsumexp(-signed_distances(provider, x) / 0.02, -1)

    h = 1e-6
    eye = torch.eye(armar.dof, dtype=DT)
    fd = torch.stack(
        [(smooth_min(q + h * eye[k]) - smooth_min(q - h * eye[k])) / (2 * h) for k in range(armar.dof)], -1
    )
    assert torch.allclose(-geometry.direction[:, 0], fd, rtol=1e-6, atol=1e-8)


def test_softmin_relative_metric_gradcheck(armar):
    """The energy's gradient and the Christoffel symbols' derivatives of the new terms."""
    M = KineticEnergyMetric(armar)
    provider = _spheres(armar, [[0.6, -0.3, 0.9], [0.3, -0.6, 0.5]])
    term = TaskSpaceRegionMetric(
        armar, provider, make_barrier("compact", sigma=1.0, d0=0.5), aggregation="softmin", relative_to=M
    )
    limits = JointLimitMetric(armar.lower, armar.upper, make_barrier("compact", sigma=1.0, d0=0.5), relative_to=M)
    q = _random_q(armar, 2, 6).requires_grad_(True)
    assert torch.autograd.gradcheck(lambda x: (M + term + limits)(x), (q,), eps=1e-6, atol=1e-5)


def test_aggregate_softmin_keeps_one_region_per_block():
    d = torch.tensor([[0.3, 0.1, 0.5, 0.2, 0.4]], dtype=DT)
    w = torch.randn(1, 5, 3, dtype=DT)
    out = aggregate_softmin(RegionGeometry(d, w), [3, 2], 1e-4)
    assert torch.allclose(out.distance, torch.tensor([[0.1, 0.2]], dtype=DT), atol=1e-6)
    assert torch.allclose(out.direction, w[:, [1, 3]], atol=1e-6)


def test_bad_relative_and_aggregation_arguments(armar):
    barrier = make_barrier("inv", sigma=1.0)
    provider = _spheres(armar, [[0.6, -0.3, 0.9]])
    with pytest.raises(MetricError, match="relative_to must be a Metric of dof 8"):
        JointLimitMetric(armar.lower, armar.upper, barrier, relative_to=EuclideanMetric(2))
    with pytest.raises(MetricError, match="rank_one form only"):
        TaskSpaceRegionMetric(armar, provider, barrier, form="isotropic", relative_to=KineticEnergyMetric(armar))
    with pytest.raises(MetricError, match="unknown aggregation 'min'; valid are: sum, softmin"):
        TaskSpaceRegionMetric(armar, provider, barrier, aggregation="min")
    with pytest.raises(MetricError, match="temperature must be a finite number > 0"):
        TaskSpaceRegionMetric(armar, provider, barrier, aggregation="softmin", temperature=0.0)


def _planar_problems(arm, provider, n, seed):
    """Collision-free start/goal pairs of the planar arm within its limits."""
    g = torch.Generator().manual_seed(seed)
    out = []
    while sum(len(x) for x in out) < n:
        q = (2 * torch.rand(4 * n, 2, generator=g, dtype=DT) - 1) * 2.8
        out.append(q[(signed_distances(provider, q) > 0.05).all(-1)])
    q = torch.cat(out)[: 2 * n]
    return q[:n], q[n:]


@pytest.mark.slow
@pytest.mark.parametrize(
    "kind, params, aggregation",
    [("inv", dict(sigma=0.05), "softmin"), ("compact", dict(sigma=1.0, d0=0.3), "softmin"), ("inv", {}, "sum")],
)
def test_relative_barriers_strictly_avoid_task_space_spheres_on_a_planar_arm(kind, params, aggregation):
    """100 random start/goal pairs of a 2-link arm among three task-space discs: the M
    geodesics cross them, the relative-to-M barrier geodesics never do (dense check) and
    are certified."""
    arm = planar_arm()
    centers = torch.tensor([[1.2, 0.9, 0.0], [-0.6, 1.3, 0.0], [0.4, -1.4, 0.0]], dtype=DT)
    provider = PointSphereProvider(
        arm, [arm.end_link] * 3 + ["link2"] * 3, torch.zeros(6, 3), [0.05] * 6, centers.repeat(2, 1), [0.25] * 6
    )
    n = 100
    q_start, q_goal = _planar_problems(arm, provider, n, seed=7)
    M = KineticEnergyMetric(arm)
    barrier = make_barrier(kind, **(params or dict(sigma=0.05)))
    G = M + TaskSpaceRegionMetric(
        arm, provider, barrier, direction="gradient", aggregation=aggregation, relative_to=M, floor=1e-4
    )
    settings = SolverSettings(num_control_points=6, num_samples=32)
    dense = torch.linspace(0, 1, 10 * 32 + 1, dtype=DT)
    m_only = solve_geodesic(M, q_start, q_goal, settings)
    m_crossing = (signed_distances(provider, m_only.positions(dense).reshape(-1, 2)) <= 0).reshape(n, -1).any(-1)
    solution = solve_geodesic(G, q_start, q_goal, settings)
    clearance = signed_distances(provider, solution.positions(dense).reshape(-1, 2)).reshape(n, -1)
    assert int(m_crossing.sum()) >= 20
    assert float(clearance.min()) > 0
    assert all(bool(c) for c in solution.certified)


def test_a_region_whose_distance_does_not_change_to_first_order_adds_nothing_relative_to_m(armar):
    """u_r = 0 (both witness points on the axes of the joints that move them, e.g. a round
    shoulder link against the torso; TALOS's strict transfers met it): the term relative to M
    is zero, not 0 / 0, and the metric and its derivatives stay finite."""
    M = KineticEnergyMetric(armar)
    provider = _spheres(armar, [[0.6, -0.3, 0.9]])
    term = TaskSpaceRegionMetric(armar, provider, make_barrier("compact", sigma=0.1, d0=0.2), relative_to=M)
    q = _random_q(armar, 3, 5).requires_grad_(True)
    distance = torch.full((3, 2), 0.01, dtype=DT)
    direction = torch.zeros(3, 2, armar.dof, dtype=DT)
    direction[:, 1, 0] = 1.0  # the second region moves with the first joint
    G = term.metric_from_geometry(RegionGeometry(distance, direction), q)
    assert bool(torch.isfinite(G).all())
    u = direction[:, 1]
    inertia = M.inverse_quadratic(q, u[:, None])[:, 0]
    b = term.barrier.evaluate_clamped(distance[:, 1], term.floor)
    expected = (b / inertia)[:, None, None] * u[:, :, None] * u[:, None, :]
    assert torch.allclose(G, expected, rtol=1e-12, atol=0)  # only the second region's term
    (grad,) = torch.autograd.grad(G.sum(), q)
    assert bool(torch.isfinite(grad).all())
