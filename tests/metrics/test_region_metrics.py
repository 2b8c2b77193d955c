"""Region-avoiding metrics: Section IV's 1-D analysis, Fig. 3's basis change, SPD, far field."""

import math

import pytest
import torch

from geodesic_transfer.errors import MetricError
from geodesic_transfer.metrics import (
    EuclideanMetric,
    FunctionMetric,
    JointLimitMetric,
    KineticEnergyMetric,
    TaskSpaceRegionMetric,
    make_barrier,
)
from geodesic_transfer.metrics.geodesic_1d import geodesic_acceleration_1d
from geodesic_transfer.metrics.regions import ConfigurationSpaceBall, ConfigurationSpaceHalfSpace
from geodesic_transfer.metrics.task_space import PointHalfSpaceProvider, PointSphereProvider
from geodesic_transfer.robot import load_robot

BARRIERS = {
    "exp": dict(sigma=2.0, lam=0.3),
    "log": dict(sigma=0.5),
    "inv": dict(sigma=1.0),
    "inv_pow": dict(sigma=0.5, n=2),
    "compact": dict(sigma=0.5, d0=1.5, n=2),
}


@pytest.mark.parametrize("kind", BARRIERS)
@pytest.mark.parametrize("m", [1.0, 2.5])
def test_1d_geodesic_acceleration_matches_closed_form(kind, m):
    """qdd = -(1/2) b'(q) / (m + b(q)) qd^2 from autograd Christoffel symbols (Sec. IV-A)."""
    barrier = make_barrier(kind, **BARRIERS[kind])
    metric = FunctionMetric(1, lambda q: (m + barrier(q[:, 0]))[:, None, None])
    q = torch.tensor([[0.05], [0.2], [0.7], [1.2]], dtype=torch.float64)
    qd = torch.tensor([[1.0], [-0.5], [2.0], [0.3]], dtype=torch.float64)
    expected = geodesic_acceleration_1d(barrier, q[:, 0], qd[:, 0], m=m)
    christoffel = metric.christoffel(q)[:, 0, 0, 0]
    assert torch.allclose(-christoffel * qd[:, 0] ** 2, expected, rtol=1e-10, atol=1e-12)
    assert torch.allclose(metric.geodesic_acceleration(q, qd)[:, 0], expected, rtol=1e-10, atol=1e-12)


def _fig3_metric(form: str, theta: float):
    normal = torch.tensor([math.cos(theta), math.sin(theta)], dtype=torch.float64)
    region = ConfigurationSpaceHalfSpace(normal, 0.0, make_barrier("inv", sigma=1.0), form=form)
    return EuclideanMetric(2) + region, normal


@pytest.mark.parametrize("theta", [0.0, 0.4, math.pi / 4, 2.0, -2.7])
def test_basis_change_accelerates_only_along_the_region_normal(theta):
    """Fig. 3c: zero acceleration along a flat region, acceleration along -v towards it."""
    metric, n = _fig3_metric("rank_one", theta)
    q = (0.5 * n)[None]  # distance 0.5 from the region {n.q <= 0}; v = -n points to it
    tangent = torch.stack([-n[1], n[0]])[None]
    assert metric.geodesic_acceleration(q, tangent).abs().max() < 1e-14
    towards = (-n)[None]
    acc = metric.geodesic_acceleration(q, towards)[0]
    assert torch.allclose(acc / acc.norm(), n, atol=1e-12)  # along -v, away from the region
    # magnitude: 1-D closed form with m = 1 along the normal
    expected = geodesic_acceleration_1d(
        make_barrier("inv", sigma=1.0), torch.tensor(0.5, dtype=torch.float64), torch.tensor(1.0, dtype=torch.float64)
    )
    assert float(acc @ n) == pytest.approx(float(expected), rel=1e-12)
    oblique = tangent - 0.5 * n[None]
    acc = metric.geodesic_acceleration(q, oblique)[0]
    assert abs(float(acc @ tangent[0])) < 1e-14  # only the normal velocity component is felt


@pytest.mark.parametrize("theta", [0.4, 2.0])
def test_isotropic_form_accelerates_parallel_motion(theta):
    """Eq. 11 as printed (no basis change): a velocity along the region is deflected."""
    metric, n = _fig3_metric("isotropic", theta)
    q = (0.5 * n)[None]
    tangent = torch.stack([-n[1], n[0]])[None]
    acc = metric.geodesic_acceleration(q, tangent)[0]
    assert acc.norm() > 0.1
    assert float(acc @ n) < 0  # pulled TOWARDS the region: the defect the basis change removes


@pytest.fixture(scope="module")
def armar():
    return load_robot("armar6", "right")


def _providers(armar):
    sphere = PointSphereProvider(armar, [armar.end_link], [[0.0, 0.0, 0.0]], [0.05], [[0.6, -0.3, -0.3]], [0.1])
    plane = PointHalfSpaceProvider(armar, armar.end_link, [0, 0, 0], 0.05, [0, 0, 1], -0.9)
    return sphere, plane


@pytest.mark.parametrize("direction", ["pinv", "gradient"])
@pytest.mark.parametrize("form", ["rank_one", "isotropic", "pullback"])
def test_summed_metric_is_spd_and_reduces_to_m_far_away(armar, direction, form):
    sphere, _ = _providers(armar)
    barrier = make_barrier("compact", sigma=1.0, d0=0.2)
    M = KineticEnergyMetric(armar)
    G = (
        M
        + JointLimitMetric(armar.lower, armar.upper, barrier)
        + TaskSpaceRegionMetric(armar, sphere, barrier, direction=direction, form=form)
    )
    g = torch.Generator().manual_seed(0)
    mid, half = (armar.lower + armar.upper) / 2, (armar.upper - armar.lower) / 2
    q = mid + 0.9 * half * (2 * torch.rand(40, 8, generator=g, dtype=torch.float64) - 1)
    Gq = G(q)
    assert torch.allclose(Gq, Gq.transpose(-1, -2), atol=1e-12)
    assert torch.linalg.eigvalsh(Gq).min() > 0
    # far from every region (compact support): G == M exactly
    q_far = mid[None].clone()
    d_sphere = sphere.distances(q_far).distance
    margins = torch.stack([q_far - armar.lower, armar.upper - q_far]).min()
    assert d_sphere.min() > 0.2 and margins > 0.2
    assert torch.equal(G(q_far), M(q_far))


def test_task_space_metric_gradcheck_and_direction(armar):
    sphere, plane = _providers(armar)
    barrier = make_barrier("inv", sigma=0.1)
    for provider in (sphere, plane):
        for direction in ("pinv", "gradient"):
            metric = TaskSpaceRegionMetric(armar, provider, barrier, direction=direction)
            q = ((armar.lower + armar.upper) / 2 + 0.1)[None].requires_grad_(True)
            assert torch.autograd.gradcheck(metric.metric_tensor, (q,))
    # gradient direction equals -grad_q d (exact first-order change of the distance)
    metric = TaskSpaceRegionMetric(armar, sphere, barrier, direction="gradient")
    q = ((armar.lower + armar.upper) / 2 + 0.2)[None].requires_grad_(True)
    d = sphere.distances(q).distance.sum()
    (grad,) = torch.autograd.grad(d, q)
    w = metric.region_geometry(q.detach()).direction[0, 0]
    assert torch.allclose(w, -grad[0], atol=1e-10)


def test_region_terms_without_witnesses_sum_as_one_region_set(armar):
    """Two simple providers (link-frame points, no ``witnesses``) under one barrier: the
    SumMetric evaluates them as one concatenated region set, equal to the terms' sum."""
    sphere, plane = _providers(armar)
    barrier = make_barrier("inv", sigma=0.1)
    terms = [TaskSpaceRegionMetric(armar, p, barrier) for p in (sphere, plane)]
    G = KineticEnergyMetric(armar) + terms[0] + terms[1]
    assert [len(group) for group in G.groups()] == [1, 2]
    q = ((armar.lower + armar.upper) / 2 + torch.linspace(-0.3, 0.3, 8, dtype=torch.float64))[None]
    q = q.repeat(3, 1) + 0.1 * torch.arange(3, dtype=torch.float64)[:, None]
    reference = sum(t.metric_tensor(q) for t in G.terms)
    assert torch.allclose(G(q), reference, rtol=1e-12, atol=1e-12)


def test_metric_bad_parameters():
    with pytest.raises(
        MetricError, match="unknown metric form 'diagonal'; valid forms are: rank_one, isotropic, pullback"
    ):
        ConfigurationSpaceBall(torch.zeros(2), torch.ones(1), make_barrier("inv", sigma=1.0), form="diagonal")
    with pytest.raises(MetricError, match="one positive radius per center"):
        ConfigurationSpaceBall(torch.zeros(2), -torch.ones(1), make_barrier("inv", sigma=1.0))
    arm = load_robot("panda")
    with pytest.raises(MetricError, match="unknown pullback direction 'transpose'"):
        TaskSpaceRegionMetric(arm, None, make_barrier("inv", sigma=1.0), direction="transpose")
    with pytest.raises(MetricError, match="damping must be a finite number > 0"):
        TaskSpaceRegionMetric(arm, None, make_barrier("inv", sigma=1.0), damping=0.0)
    with pytest.raises(MetricError, match="lower < upper"):
        JointLimitMetric(torch.ones(2), torch.zeros(2), make_barrier("inv", sigma=1.0))


def test_half_spaces_with_a_non_unit_normal_keep_their_region(armar):
    """{n.q <= offset} with |n| = 2: q = (0.75, 0) has n.q = 1.5 > 1, outside, at distance
    0.25 (the offset is scaled with the normal); the task-space half-space likewise."""
    barrier = make_barrier("inv", sigma=1.0)
    region = ConfigurationSpaceHalfSpace(torch.tensor([2.0, 0.0]), 1.0, barrier)
    q = torch.tensor([[0.75, 0.0]], dtype=torch.float64)
    assert float(region.region_distances(q)[0, 0]) == pytest.approx(0.25, abs=1e-15)
    q_arm = ((armar.lower + armar.upper) / 2)[None]
    unit = PointHalfSpaceProvider(armar, armar.end_link, [0, 0, 0], 0.05, [0, 0, 1], -0.9).distances(q_arm)
    scaled = PointHalfSpaceProvider(armar, armar.end_link, [0, 0, 0], 0.05, [0, 0, 3], -2.7).distances(q_arm)
    assert torch.allclose(unit.distance, scaled.distance, atol=1e-14)
    assert torch.allclose(unit.point_b, scaled.point_b, atol=1e-14)
