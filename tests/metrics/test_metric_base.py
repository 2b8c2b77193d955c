"""The metric interface: derived quantities are right for any G(q)."""

import pytest
import torch

from geodesic_transfer.errors import MetricError
from geodesic_transfer.metrics.base import EuclideanMetric, FunctionMetric, SumMetric
from geodesic_transfer.metrics.kinetic import KineticEnergyMetric
from geodesic_transfer.robot import load_robot


def polar_like(q):
    """A non-flat 2-D metric: G = diag(1, (1 + q0^2)^2) (Christoffels known in closed form)."""
    g11 = (1 + q[:, 0] ** 2) ** 2
    G = torch.zeros(q.shape[0], 2, 2, dtype=q.dtype)
    G = G + torch.diag_embed(torch.stack([torch.ones_like(g11), g11], -1))
    return G


def test_christoffel_symbols_closed_form():
    metric = FunctionMetric(2, polar_like)
    q = torch.tensor([[0.3, -0.2], [-1.1, 0.7]], dtype=torch.float64)
    gamma = metric.christoffel(q)
    r = q[:, 0]
    f = (1 + r**2) ** 2
    df = 4 * r * (1 + r**2)
    # Gamma^0_11 = -1/2 f', Gamma^1_01 = Gamma^1_10 = f'/(2f), the rest 0
    assert torch.allclose(gamma[:, 0, 1, 1], -0.5 * df)
    assert torch.allclose(gamma[:, 1, 0, 1], df / (2 * f))
    assert torch.allclose(gamma[:, 1, 1, 0], df / (2 * f))
    assert gamma[:, 0, 0, 0].abs().max() == 0 and gamma[:, 1, 1, 1].abs().max() == 0


def test_geodesic_acceleration_equals_christoffel_contraction():
    arm = load_robot("armar6", "left")
    metric = KineticEnergyMetric(arm)
    g = torch.Generator().manual_seed(0)
    q = arm.lower + (arm.upper - arm.lower) * torch.rand(5, 8, generator=g, dtype=torch.float64)
    qd = torch.randn(5, 8, generator=g, dtype=torch.float64)
    expected = -torch.einsum("bijk,bj,bk->bi", metric.christoffel(q), qd, qd)
    assert torch.allclose(metric.geodesic_acceleration(q, qd), expected, atol=1e-10)


def test_metric_derivative_matches_central_differences():
    arm = load_robot("panda")
    metric = KineticEnergyMetric(arm)
    q = (arm.lower + arm.upper)[None] / 2 + 0.1
    dG = metric.metric_derivative(q)
    h = 1e-6
    for k in range(arm.dof):
        e = torch.zeros(arm.dof, dtype=torch.float64)
        e[k] = h
        fd = (metric(q + e) - metric(q - e)) / (2 * h)
        assert (fd - dG[..., k]).abs().max() < 1e-8


def test_sums_energy_length_norm():
    a, b = EuclideanMetric(3, 2.0), EuclideanMetric(3, 1.0)
    s = a + b + a
    assert isinstance(s, SumMetric) and len(s.terms) == 3
    q = torch.zeros(2, 10, 3, dtype=torch.float64)
    qd = torch.ones(2, 10, 3, dtype=torch.float64)
    w = torch.full((10,), 0.1, dtype=torch.float64)
    assert torch.allclose(s.curve_energy(q, qd, w), torch.full((2,), 0.5 * 5 * 3, dtype=torch.float64))
    assert torch.allclose(s.curve_length(q, qd, w), torch.full((2,), (5 * 3) ** 0.5, dtype=torch.float64))
    assert s.norm(q[:, 0], qd[:, 0]).tolist() == pytest.approx([15**0.5] * 2)
    with pytest.raises(MetricError, match="different dimensions"):
        EuclideanMetric(2) + EuclideanMetric(3)
