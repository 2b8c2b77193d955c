"""Barrier functions: closed forms vs autograd, the paper's 1-D accelerations, the compact barrier,
the floor extension and the strictness facts of docs/method.md, 2.1."""

from __future__ import annotations

import math

import pytest
import torch

from geodesic_transfer.errors import MetricError
from geodesic_transfer.metrics.barrier_base import Barrier, StrictBarrier
from geodesic_transfer.metrics.barriers import (
    BARRIER_KINDS,
    CompactBarrier,
    ExponentialBarrier,
    InverseBarrier,
    InversePowerBarrier,
    LogarithmicBarrier,
    make_barrier,
)
from geodesic_transfer.metrics.geodesic_1d import geodesic_acceleration_1d

F64 = torch.float64

BARRIERS = [
    ExponentialBarrier(sigma=2.0, lam=0.3),
    LogarithmicBarrier(sigma=0.7),
    LogarithmicBarrier(sigma=0.7, d0=0.8),
    InverseBarrier(sigma=1.0),
    InversePowerBarrier(sigma=0.5, n=1),
    InversePowerBarrier(sigma=0.5, n=2),
    InversePowerBarrier(sigma=1.5, n=3),
    CompactBarrier(sigma=1.0, d0=0.4, n=2),
    CompactBarrier(sigma=2.0, d0=1.0),  # the default n = 1
]
IDS = [repr(b) for b in BARRIERS]


def _autograd_derivatives(fn, d):
    d = d.clone().requires_grad_(True)
    b = fn(d)
    (g,) = torch.autograd.grad(b.sum(), d, create_graph=True)
    (h,) = torch.autograd.grad(g.sum(), d)
    return b.detach(), g.detach(), h


def _points():
    # many positive distances, including beyond the compact support d0
    return torch.cat([torch.logspace(-3, 0.5, 200, dtype=F64), torch.linspace(0.05, 2.0, 57, dtype=F64)])


# --------------------------------------------------------------------------------------------
# closed forms vs autograd
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("barrier", BARRIERS, ids=IDS)
def test_closed_form_derivatives_match_autograd(barrier: Barrier):
    d = _points()
    b, g, h = _autograd_derivatives(barrier, d)
    torch.testing.assert_close(barrier.derivative(d), g, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(barrier.second_derivative(d), h, rtol=1e-12, atol=1e-12)
    assert torch.isfinite(b).all()


@pytest.mark.parametrize("barrier", BARRIERS, ids=IDS)
def test_closed_form_derivatives_match_finite_differences(barrier: Barrier):
    d = torch.linspace(0.02, 1.5, 101, dtype=F64)
    eps = 1e-6
    fd1 = (barrier(d + eps) - barrier(d - eps)) / (2 * eps)
    fd2 = (barrier.derivative(d + eps) - barrier.derivative(d - eps)) / (2 * eps)
    scale1 = 1 + barrier.derivative(d).abs()
    scale2 = 1 + barrier.second_derivative(d).abs()
    assert ((fd1 - barrier.derivative(d)).abs() / scale1).max() < 1e-6
    assert ((fd2 - barrier.second_derivative(d)).abs() / scale2).max() < 1e-6


@pytest.mark.parametrize("barrier", BARRIERS, ids=IDS)
def test_gradcheck_and_gradgradcheck(barrier: Barrier):
    d = torch.tensor([[0.07, 0.2], [0.35, 0.9]], dtype=F64, requires_grad=True)
    assert torch.autograd.gradcheck(barrier, (d,))
    assert torch.autograd.gradgradcheck(barrier, (d,))


@pytest.mark.parametrize("barrier", BARRIERS, ids=IDS)
def test_batched_any_shape_and_dtype(barrier: Barrier):
    d = torch.rand(3, 4, 5, dtype=torch.float32) + 0.05
    out = barrier(d)
    assert out.shape == d.shape and out.dtype == torch.float32
    flat = barrier(d.reshape(-1)).reshape(d.shape)
    torch.testing.assert_close(out, flat)
    assert barrier.evaluate_clamped(d).dtype == torch.float32
    assert barrier(torch.tensor(0.5, dtype=F64)).shape == ()


# --------------------------------------------------------------------------------------------
# paper's printed 1-D geodesic accelerations (Section IV-A, after Eq. (9))
# --------------------------------------------------------------------------------------------


def test_acceleration_exp_matches_printed_form():
    sigma, lam = 1.7, 0.4
    barrier = ExponentialBarrier(sigma, lam)
    q = torch.linspace(-1.0, 1.5, 91, dtype=F64)
    qd = torch.linspace(-2.0, 2.0, 91, dtype=F64)
    printed = q / ((lam**2 / sigma) * torch.exp(q**2 / lam**2) + lam**2) * qd**2
    acc = geodesic_acceleration_1d(barrier, q, qd)
    torch.testing.assert_close(acc, printed, rtol=1e-12, atol=1e-14)
    # no acceleration at the region itself: the exponential barrier is soft
    one = torch.ones(1, dtype=F64)
    assert geodesic_acceleration_1d(barrier, 0 * one, one) == 0


def test_acceleration_log_matches_printed_form():
    # The printed form 1/2 sigma / (q - sigma q log q) qd^2 HOLDS exactly (m = 1).
    sigma = 0.6
    barrier = LogarithmicBarrier(sigma)
    q = torch.linspace(0.01, 2.0, 120, dtype=F64)  # exp(1/sigma) ~ 5.3: no pole in this range
    qd = torch.full_like(q, 1.3)
    printed = 0.5 * sigma / (q - sigma * q * torch.log(q)) * qd**2
    acc = geodesic_acceleration_1d(barrier, q, qd)
    torch.testing.assert_close(acc, printed, rtol=1e-12, atol=0)


def test_acceleration_log_pole_where_metric_vanishes():
    # Paper: "infinite accelerations when sigma log(q) = 1", i.e. q = exp(1/sigma) (the printed
    # log^{-1}(sigma^{-1}) is the inverse function of log, not 1/log). In general q = exp(m/sigma),
    # where the 1-D metric m + b(q) vanishes; beyond it the metric is indefinite.
    sigma, m = 0.8, 1.0
    barrier = LogarithmicBarrier(sigma)
    q_pole = math.exp(m / sigma)
    q = torch.tensor([q_pole * (1 - 1e-9), q_pole * (1 + 1e-9)], dtype=F64)
    acc = geodesic_acceleration_1d(barrier, q, torch.ones(2, dtype=F64), m)
    assert acc[0] > 1e7 and acc[1] < -1e7  # sign flips through the pole
    assert float(m + barrier(q[1:])) < 0  # not a metric beyond the pole


def test_acceleration_inv_exact_form_and_printed_limit():
    # Exact (m = 1): qdd = -(1/2)(-sigma/q^2)/(1 + sigma/q) qd^2 = sigma qd^2 / (2 q (q + sigma)).
    # The paper prints qd^2 / (2 q): that is only the limit q -> 0 (or sigma -> infinity); e.g.
    # at q = sigma the printed value is twice the exact one. DISCREPANCY noted.
    sigma = 1.0
    barrier = InverseBarrier(sigma)
    q = torch.logspace(-4, 1, 100, dtype=F64)
    qd = torch.linspace(0.1, 3.0, 100, dtype=F64)
    exact = sigma * qd**2 / (2 * q * (q + sigma))
    acc = geodesic_acceleration_1d(barrier, q, qd)
    torch.testing.assert_close(acc, exact, rtol=1e-12, atol=0)
    printed = qd**2 / (2 * q)
    ratio = acc / printed  # = sigma / (q + sigma)
    torch.testing.assert_close(ratio, sigma / (q + sigma), rtol=1e-12, atol=0)
    assert abs(float(ratio[0]) - 1.0) < 2e-4  # q = 1e-4: printed form is the q -> 0 limit
    one = torch.ones(1, dtype=F64)
    at_sigma = geodesic_acceleration_1d(barrier, sigma * one, one)
    assert float(at_sigma) == pytest.approx(0.5 * 1 / (2 * sigma))  # half the printed 1/(2q)
    # large sigma: exact -> printed
    big = geodesic_acceleration_1d(InverseBarrier(1e8), q, qd)
    torch.testing.assert_close(big, printed, rtol=1e-6, atol=0)


def test_acceleration_points_away_from_region_for_strict_barriers():
    q = torch.logspace(-3, -0.5, 30, dtype=F64)
    for barrier in BARRIERS:
        if barrier.is_strict:
            acc = geodesic_acceleration_1d(barrier, q, torch.ones_like(q))
            assert (acc > 0).all(), barrier


def test_acceleration_rejects_inside_unless_clamped():
    barrier = InverseBarrier(1.0, floor=1e-3)
    q = torch.tensor([-0.1, 0.5], dtype=F64)
    with pytest.raises(MetricError, match="only defined for q > 0.*clamped=True"):
        geodesic_acceleration_1d(barrier, q, torch.ones(2, dtype=F64))
    acc = geodesic_acceleration_1d(barrier, q, torch.ones(2, dtype=F64), clamped=True)
    assert torch.isfinite(acc).all() and (acc > 0).all()
    with pytest.raises(MetricError, match="'m'"):
        geodesic_acceleration_1d(barrier, q[1:], q[1:], m=-1.0)
    with pytest.raises(MetricError, match="must be a Barrier"):
        geodesic_acceleration_1d(lambda d: d, q, q)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# compact barrier
# --------------------------------------------------------------------------------------------


def test_compact_barrier_formula_and_near_zero_limit():
    sigma, d0, n = 1.3, 0.5, 2
    barrier = CompactBarrier(sigma, d0, n)
    d = torch.linspace(0.01, 0.49, 50, dtype=F64)
    torch.testing.assert_close(barrier(d), sigma * (1 - d / d0) ** 3 / d**n, rtol=1e-14, atol=0)
    tiny = torch.tensor([1e-6, 1e-8], dtype=F64)
    limit = torch.full_like(tiny, sigma)
    torch.testing.assert_close(barrier(tiny) * tiny**n, limit, rtol=1e-5, atol=0)
    assert barrier.length_diverges_at_boundary
    assert not CompactBarrier(sigma, d0, n=1).length_diverges_at_boundary


def test_compact_barrier_zero_beyond_support():
    barrier = CompactBarrier(sigma=2.0, d0=0.3, n=2)
    d = torch.tensor([0.3, 0.300001, 0.5, 1.0, 100.0], dtype=F64, requires_grad=True)
    b = barrier(d)
    assert (b == 0).all()
    assert (barrier.derivative(d) == 0).all() and (barrier.second_derivative(d) == 0).all()
    (g,) = torch.autograd.grad(b.sum(), d)
    assert (g == 0).all()
    assert (barrier.evaluate_clamped(d) == 0).all()


def test_compact_barrier_is_c2_at_d0():
    d0 = 0.4
    barrier = CompactBarrier(sigma=1.0, d0=d0, n=2)
    for eps in (1e-3, 1e-4, 1e-5):
        left = torch.tensor([d0 - eps], dtype=F64)
        right = torch.tensor([d0 + eps], dtype=F64)
        # from the left b ~ c eps^3, b' ~ -3 c eps^2, b'' ~ 6 c eps with c = sigma / d0^(n+3);
        # from the right all three are 0: the jumps vanish as eps -> 0
        c = 1.0 / d0**5
        assert 0 < float(barrier(left) - barrier(right)) < 1.1 * c * eps**3
        jump1 = float(barrier.derivative(left) - barrier.derivative(right))
        jump2 = float(barrier.second_derivative(left) - barrier.second_derivative(right))
        assert 0 < -jump1 < 1.1 * 3 * c * eps**2
        assert 0 < jump2 < 1.1 * 6 * c * eps
    # finite differences straddling d0 agree with the closed forms (no kink in b, b')
    h = 1e-5
    at = torch.tensor([d0], dtype=F64)
    fd1 = (barrier(at + h) - barrier(at - h)) / (2 * h)
    fd2 = (barrier(at + h) - 2 * barrier(at) + barrier(at - h)) / h**2
    assert abs(float(fd1)) < 1e-8 and abs(float(fd2)) < 1e-3
    # the third derivative jumps: the barrier is C2, not C3
    fd3_left = (barrier.second_derivative(at - 2 * h) - barrier.second_derivative(at - h)) / -h
    assert abs(float(fd3_left)) > 1.0


def test_compact_barrier_positive_decreasing_convex_and_blows_up():
    barrier = CompactBarrier(sigma=1.0, d0=1.0, n=1)
    d = torch.linspace(1e-4, 0.999, 500, dtype=F64)
    assert (barrier(d) > 0).all()
    assert (barrier.derivative(d) < 0).all()
    assert (barrier.second_derivative(d) > 0).all()
    assert float(barrier(torch.tensor(1e-12, dtype=F64))) > 1e11
    assert float(barrier(torch.tensor(0.0, dtype=F64))) == math.inf


# --------------------------------------------------------------------------------------------
# inside the region: exact +inf, and the floor extension
# --------------------------------------------------------------------------------------------

STRICT = [b for b in BARRIERS if b.is_strict]
STRICT_IDS = [repr(b) for b in STRICT]


@pytest.mark.parametrize("barrier", STRICT, ids=STRICT_IDS)
def test_exact_values_inside_region_are_infinite_without_nan_gradients(barrier: StrictBarrier):
    d = torch.tensor([-1.0, -1e-9, 0.0, 0.2], dtype=F64, requires_grad=True)
    b = barrier(d)
    assert (b[:3] == math.inf).all() and torch.isfinite(b[3])
    assert (barrier.derivative(d)[:3] == -math.inf).all()
    assert (barrier.second_derivative(d)[:3] == math.inf).all()
    (g,) = torch.autograd.grad(b[3] + 0 * b[:3].clamp(max=0).sum(), d)
    assert torch.isfinite(g).all()
    assert torch.isnan(barrier(torch.tensor([math.nan], dtype=F64))).all()


@pytest.mark.parametrize("barrier", STRICT, ids=STRICT_IDS)
def test_floor_extension_is_finite_c2_convex_and_pushes_out(barrier: StrictBarrier):
    f = 0.05
    d = torch.cat([torch.linspace(-2.0, f, 300, dtype=F64), torch.linspace(f, 0.3, 50, dtype=F64)])
    ext = barrier.evaluate_clamped(d, d_min=f)
    assert torch.isfinite(ext).all()
    # continuity of value, first and second derivative at the floor
    ft = torch.tensor([f], dtype=F64)
    for eps in (1e-6, 1e-8):
        lo, hi = ft - eps, ft + eps
        b0, b1, b2 = (float(x(ft)) for x in (barrier, barrier.derivative, barrier.second_derivative))
        tol = 1.01 * eps * abs(b1) + eps**2 * b2
        assert abs(float(barrier.evaluate_clamped(lo, f)) - b0) <= tol
        assert abs(float(barrier(hi)) - b0) <= tol
        assert abs(float(barrier.derivative_clamped(lo, f)) - b1) <= 1.01 * eps * b2
        assert abs(float(barrier.derivative(hi)) - b1) <= 1.01 * eps * b2
        assert float(barrier.second_derivative_clamped(lo, f)) == pytest.approx(b2, rel=1e-14)
        assert float(barrier.second_derivative(hi)) == pytest.approx(b2, rel=1e-3)
    # matches the exact barrier above the floor
    above = d[d >= f]
    torch.testing.assert_close(barrier.evaluate_clamped(above, f), barrier(above), rtol=1e-14, atol=0)
    # closed-form derivatives of the extension match autograd (float64, both sides)
    _, g, h = _autograd_derivatives(lambda x: barrier.evaluate_clamped(x, f), d)
    torch.testing.assert_close(barrier.derivative_clamped(d, f), g, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(barrier.second_derivative_clamped(d, f), h, rtol=1e-12, atol=1e-12)
    # gradient points to increasing d: dE/dd < 0 everywhere below the floor; convex
    below = d[d < f]
    assert (barrier.derivative_clamped(below, f) < 0).all()
    assert (barrier.second_derivative_clamped(below, f) > 0).all()
    assert (ext[1:300] < ext[:299]).all()  # strictly decreasing in d inside the region
    # a gradient step from inside the region moves out (towards larger d)
    x = torch.tensor([-0.5], dtype=F64, requires_grad=True)
    barrier.evaluate_clamped(x, f).sum().backward()
    assert float(x.grad) < 0


@pytest.mark.parametrize("barrier", STRICT, ids=STRICT_IDS)
def test_floor_extension_gradcheck(barrier: StrictBarrier):
    fn = lambda x: barrier.evaluate_clamped(x, 0.1)  # noqa: E731
    d = torch.tensor([-0.4, 0.03, 0.15, 0.6], dtype=F64, requires_grad=True)
    assert torch.autograd.gradcheck(fn, (d,))
    assert torch.autograd.gradgradcheck(fn, (d,))


def test_default_floor_and_float32_default_extension_finite():
    assert InverseBarrier(1.0).d_floor == pytest.approx(1e-6)
    assert CompactBarrier(1.0, d0=0.2).d_floor == pytest.approx(2e-7)
    assert InverseBarrier(1.0, floor=1e-3).d_floor == 1e-3
    for barrier in (InverseBarrier(1.0), InversePowerBarrier(1.0, 2), LogarithmicBarrier(1.0)):
        d = torch.tensor([-1.0, -1e-3, 0.0, 1e-7, 1e-3], dtype=torch.float32, requires_grad=True)
        b = barrier.evaluate_clamped(d)
        (g,) = torch.autograd.grad(b.sum(), d)
        assert torch.isfinite(b).all() and torch.isfinite(g).all() and (g < 0).all()


def test_floor_extension_overflow_raises():
    barrier = InversePowerBarrier(1.0, n=6)  # b''(1e-6) = 42e48 overflows float32
    with pytest.raises(MetricError, match="overflow.*raise the floor"):
        barrier.evaluate_clamped(torch.tensor([0.5], dtype=torch.float32))
    assert torch.isfinite(barrier.evaluate_clamped(torch.tensor([-0.5], dtype=F64)))


def test_exponential_barrier_is_soft_and_symmetric():
    barrier = ExponentialBarrier(sigma=3.0, lam=0.2)
    assert float(barrier(torch.tensor(0.0))) == pytest.approx(3.0)
    d = torch.linspace(-1, 1, 21, dtype=F64)
    torch.testing.assert_close(barrier(d), barrier(-d))
    torch.testing.assert_close(barrier.evaluate_clamped(d), barrier(d))
    assert not barrier.is_strict and not isinstance(barrier, StrictBarrier)
    assert float(barrier(torch.tensor(2.0, dtype=F64))) < 1e-40


def test_log_barrier_negative_beyond_one():
    barrier = LogarithmicBarrier(2.0)
    assert float(barrier(torch.tensor(1.0, dtype=F64))) == 0.0
    assert float(barrier(torch.tensor(3.0, dtype=F64))) < 0.0
    assert not barrier.length_diverges_at_boundary


def test_log_barrier_with_influence_distance_is_positive_c1_and_zero_beyond():
    sigma, d0 = 2.0, 0.5
    barrier = LogarithmicBarrier(sigma, d0=d0)
    d = torch.linspace(1e-4, d0 - 1e-6, 400, dtype=F64)
    x = d / d0
    torch.testing.assert_close(barrier(d), sigma * (x - 1 - torch.log(x)), rtol=1e-14, atol=0)
    assert (barrier(d) > 0).all() and (barrier.derivative(d) < 0).all() and (barrier.second_derivative(d) > 0).all()
    # near the region it grows like the paper's -sigma log(d), up to a constant
    tiny = torch.tensor([1e-6, 1e-9], dtype=F64)
    torch.testing.assert_close(
        barrier(tiny) + sigma * torch.log(tiny), sigma * (math.log(d0) - 1) + 0 * tiny, atol=1e-5, rtol=0
    )
    beyond = torch.tensor([d0, 0.7, 3.0, 100.0], dtype=F64)
    assert (barrier(beyond) == 0).all() and (barrier.derivative(beyond) == 0).all()
    assert barrier.support == d0 and barrier.length_scale == d0
    for eps in (1e-3, 1e-4):  # C1 at d0: b and b' continuous (b'' jumps by sigma / d0^2)
        left = torch.tensor([d0 - eps], dtype=F64)
        assert 0 < float(barrier(left)) < sigma * eps**2 / d0**2
        assert 0 < -float(barrier.derivative(left)) < 1.01 * sigma * eps / d0**2
    assert make_barrier("log", sigma=1.0, d0=1.0) == LogarithmicBarrier(1.0, d0=1.0)


# --------------------------------------------------------------------------------------------
# strictness (docs/method.md, 2.1): metric length of a path running into the region
# --------------------------------------------------------------------------------------------


def _length_to_region(barrier: Barrier, eps: float, num: int = 20001) -> float:
    """Integral of sqrt(b(d)) dd from eps to 1, trapezoid rule in s = log d."""
    s = torch.linspace(math.log(eps), 0.0, num, dtype=F64)
    d = torch.exp(s)
    return float(torch.trapezoid(torch.sqrt(barrier(d)) * d, s))


def test_metric_length_converges_for_inverse_diverges_for_inverse_square():
    sigma = 1.0
    epss = [1e-4, 1e-8, 1e-12, 1e-16]
    inv = [_length_to_region(InverseBarrier(sigma), e) for e in epss]
    sq = [_length_to_region(InversePowerBarrier(sigma, 2), e) for e in epss]
    # sigma/d: 2 sqrt(sigma) (1 - sqrt(eps)) -> 2 sqrt(sigma): finite, the boundary can be touched
    for e, val in zip(epss, inv, strict=True):
        assert val == pytest.approx(2 * math.sqrt(sigma) * (1 - math.sqrt(e)), rel=1e-6)
    assert inv[-1] - inv[-2] < 1e-5
    # sigma/d^2: sqrt(sigma) log(1/eps) -> infinity: the boundary is infinitely far
    for e, val in zip(epss, sq, strict=True):
        assert val == pytest.approx(math.sqrt(sigma) * math.log(1 / e), rel=1e-6)
    assert all(b - a > 9.0 for a, b in zip(sq, sq[1:], strict=False))
    assert not InverseBarrier(sigma).length_diverges_at_boundary
    assert InversePowerBarrier(sigma, 2).length_diverges_at_boundary
    # log barrier: finite length too (sqrt(-log d) is integrable at 0)
    logs = [_length_to_region(LogarithmicBarrier(1.0), e) for e in epss]
    assert logs[-1] - logs[-2] < 1e-6
    assert logs[-1] == pytest.approx(math.sqrt(math.pi) / 2, rel=1e-4)


# --------------------------------------------------------------------------------------------
# factory and validation
# --------------------------------------------------------------------------------------------


def test_make_barrier_builds_every_kind():
    assert make_barrier("exp", sigma=1.0, lam=0.1) == ExponentialBarrier(1.0, 0.1)
    assert make_barrier("exp", **{"sigma": 1.0, "lambda": 0.1}) == ExponentialBarrier(1.0, 0.1)
    assert make_barrier("log", sigma=1) == LogarithmicBarrier(1.0)
    assert make_barrier("inv", sigma=1.0, floor=1e-3) == InverseBarrier(1.0, floor=1e-3)
    assert make_barrier("inv_pow", sigma=2.0, n=3) == InversePowerBarrier(2.0, 3)
    assert make_barrier("compact", sigma=1.0, d0=0.1) == CompactBarrier(1.0, 0.1, 1)
    assert set(BARRIER_KINDS) == {"exp", "log", "inv", "inv_pow", "compact"}
    for kind, cls in BARRIER_KINDS.items():
        assert cls.name == kind


def test_make_barrier_errors():
    valid = r"'exp', 'log', 'inv', 'inv_pow', 'compact'"
    with pytest.raises(MetricError, match=r"unknown barrier kind 'quadratic'.*" + valid):
        make_barrier("quadratic", sigma=1.0)
    with pytest.raises(MetricError, match=r"unknown parameter 'lam'.*sigma"):
        make_barrier("inv", sigma=1.0, lam=2.0)
    with pytest.raises(MetricError, match=r"unknown parameter 'floor'"):
        make_barrier("exp", sigma=1.0, lam=1.0, floor=0.1)
    with pytest.raises(MetricError, match=r"missing required parameter\(s\) n"):
        make_barrier("inv_pow", sigma=1.0)
    with pytest.raises(MetricError, match=r"both 'lambda' and 'lam'"):
        make_barrier("exp", sigma=1.0, lam=1.0, **{"lambda": 1.0})


@pytest.mark.parametrize(
    ("build", "param"),
    [
        (lambda: InverseBarrier(0.0), "sigma"),
        (lambda: InverseBarrier(-1.0), "sigma"),
        (lambda: InverseBarrier(math.inf), "sigma"),
        (lambda: InverseBarrier("1"), "sigma"),
        (lambda: ExponentialBarrier(1.0, 0.0), "lam"),
        (lambda: InversePowerBarrier(1.0, 0), "n"),
        (lambda: InversePowerBarrier(1.0, 1.5), "n"),
        (lambda: InversePowerBarrier(1.0, True), "n"),
        (lambda: CompactBarrier(1.0, -0.1), "d0"),
        (lambda: CompactBarrier(1.0, 0.1, floor=0.2), "floor"),
        (lambda: LogarithmicBarrier(1.0, floor=0.0), "floor"),
    ],
)
def test_parameter_validation_names_the_parameter(build, param):
    with pytest.raises(MetricError, match=f"'{param}'"):
        build()


def test_bad_d_min_raises():
    with pytest.raises(MetricError, match="'d_min'"):
        InverseBarrier(1.0).evaluate_clamped(torch.ones(2), d_min=-1.0)
