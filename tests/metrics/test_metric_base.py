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


def test_one_configuration_gives_one_matrix_for_every_metric():
    """metric(q) of a (d,) configuration is (d, d) for every metric (some subclasses'
    metric_tensor alone gave (d, d), others (1, d, d) or an IndexError); inner and norm of
    (d,) vectors are 0-d."""
    from geodesic_transfer.metrics.barriers import InverseBarrier
    from geodesic_transfer.metrics.joint_limits import JointLimitMetric

    arm = load_robot("armar6", "right")
    q = (arm.lower + arm.upper) / 2
    v = torch.linspace(-1.0, 1.0, 8, dtype=torch.float64)
    for metric in (
        KineticEnergyMetric(arm),
        JointLimitMetric(arm.lower, arm.upper, InverseBarrier(1.0)),
        EuclideanMetric(8),
    ):
        G = metric(q)
        assert G.shape == (8, 8) and torch.equal(G, metric(q[None])[0])
        assert metric.inner(q, v, v).shape == () and metric.norm(q, v) == pytest.approx(float(v @ G @ v) ** 0.5)
        assert torch.equal(metric.norm(q[None], v[None]), metric.norm(q, v)[None])


def test_wrong_shapes_are_refused_with_the_expected_shape():
    from geodesic_transfer.errors import ConfigurationError

    metric = EuclideanMetric(3)
    q, w = torch.zeros(2, 10, 3, dtype=torch.float64), torch.full((10,), 0.1, dtype=torch.float64)
    with pytest.raises(ConfigurationError, match=r"q has shape \(2, 10, 4\); expected \(B, N, d\) with d = 3"):
        metric.curve_energy(torch.zeros(2, 10, 4, dtype=torch.float64), q, w)
    with pytest.raises(ConfigurationError, match=r"qd is \(2, 9, 3\) torch.float64; give it q's shape"):
        metric.curve_length(q, q[:, :9], w)
    with pytest.raises(ConfigurationError, match=r"weights is \(9,\) torch.float64; give one floating-point"):
        metric.curve_energy(q, q, w[:9])
    with pytest.raises(ConfigurationError, match=r"u is \(2, 2\) torch.float64; give it q's shape and dtype"):
        metric.inner(q[:, 0], q[:, 0, :2], q[:, 0])
    with pytest.raises(ConfigurationError, match=r"v is \(2, 3\) torch.float32"):
        metric.norm(q[:, 0], q[:, 0].float())
    with pytest.raises(ConfigurationError, match=r"q has shape \(2, 10, 3\); this metric expects \(B, 3\) or \(3,\)"):
        metric(q)
    with pytest.raises(ConfigurationError, match=r"q has type ndarray; pass a floating-point torch tensor"):
        metric(q.numpy())
    with pytest.raises(ConfigurationError, match=r"v is \(4, 3\) torch.float64; give it q's shape and dtype, \(3,\)"):
        metric.norm(q[0, 0], q[0, :4])  # the shapes as passed, not padded
    with pytest.raises(ConfigurationError, match=r"q has dtype torch.int64"):
        metric(torch.zeros(2, 3, dtype=torch.long))
