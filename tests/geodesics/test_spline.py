"""Not-a-knot cubic spline with fixed end points: exactness, derivatives, batching, errors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from geodesic_transfer.errors import SolverError
from geodesic_transfer.geodesics.spline import CubicSpline, knot_times, spline_basis

F64 = torch.float64


def _random_spline(b=3, k=5, d=4, dtype=F64, seed=0):
    g = torch.Generator().manual_seed(seed)
    q_i = torch.randn(b, d, generator=g, dtype=F64).to(dtype)
    q_f = torch.randn(b, d, generator=g, dtype=F64).to(dtype)
    c = torch.randn(b, k, d, generator=g, dtype=F64).to(dtype)
    return CubicSpline(q_i, q_f, c)


@pytest.mark.parametrize("k", [1, 2, 3, 8])
def test_end_points_exact(k):
    spline = _random_spline(k=k)
    ends = spline.positions(torch.tensor([0.0, 1.0], dtype=F64))
    assert (ends[:, 0] - spline.q_i).abs().max() <= 1e-14
    assert (ends[:, 1] - spline.q_f).abs().max() <= 1e-14


@pytest.mark.parametrize("k", [1, 2, 3, 8])
def test_interpolates_knots(k):
    spline = _random_spline(k=k)
    at_knots = spline.positions(spline.knot_times)
    torch.testing.assert_close(at_knots, spline.knots, rtol=0, atol=1e-13)
    assert spline.knots.shape == (3, k + 2, 4)
    torch.testing.assert_close(knot_times(k), torch.arange(k + 2, dtype=F64) / (k + 1))


@pytest.mark.parametrize("k", [1, 2, 4, 9])
def test_derivatives_match_finite_differences(k):
    spline = _random_spline(k=k)
    t = torch.linspace(0.003, 0.997, 157, dtype=F64)
    # the third derivative jumps at knots: keep the acceleration stencils inside one piece
    t = t[(t[:, None] - knot_times(k)[None]).abs().min(1).values > 1e-4]
    h = 1e-6
    fd_vel = (spline.positions(t + h) - spline.positions(t - h)) / (2 * h)
    fd_acc = (spline.velocities(t + h) - spline.velocities(t - h)) / (2 * h)
    torch.testing.assert_close(spline.velocities(t), fd_vel, rtol=0, atol=1e-7)
    torch.testing.assert_close(spline.accelerations(t), fd_acc, rtol=0, atol=1e-7 * (k + 1) ** 2)
    # one-sided differences at the very ends
    t0 = torch.tensor([0.0, h, 2 * h], dtype=F64)
    p = spline.positions(t0)
    fd0 = (-3 * p[:, 0] + 4 * p[:, 1] - p[:, 2]) / (2 * h)
    v0 = spline.velocities(t0[:1])[:, 0]
    torch.testing.assert_close(v0, fd0, rtol=0, atol=1e-7 * (k + 1) ** 2)


def test_c2_across_interior_knots():
    k = 6
    spline = _random_spline(k=k)
    tk = knot_times(k)[1:-1]
    eps = 1e-11
    for fn in (spline.positions, spline.velocities, spline.accelerations):
        torch.testing.assert_close(fn(tk - eps), fn(tk + eps), rtol=0, atol=1e-5)
    # the third derivative does jump at the interior knots 2..K-1 (not at t_1, t_K: not-a-knot)
    a = spline.accelerations
    jump = ((a(tk + 1e-6) - a(tk)) - (a(tk) - a(tk - 1e-6))) / 1e-6
    assert jump[:, 1:-1].abs().max() > 1.0
    assert jump[:, [0, -1]].abs().max() < 1e-3


@pytest.mark.parametrize("k", [1, 2, 7])
def test_straight_line_initial_guess(k):
    q_i = torch.tensor([[0.0, 1.0, -2.0], [3.0, 3.0, 3.0]], dtype=F64)
    q_f = torch.tensor([[1.0, -1.0, 0.5], [3.0, 3.0, 3.0]], dtype=F64)  # second: zero length
    spline = CubicSpline.from_endpoints(q_i, q_f, k)
    assert spline.control_points.shape == (2, k, 3)
    t = torch.linspace(0, 1, 41, dtype=F64)
    line = q_i[:, None] + t[None, :, None] * (q_f - q_i)[:, None]
    pos, vel, acc = spline.evaluate(t)
    torch.testing.assert_close(pos, line, rtol=0, atol=1e-14)
    torch.testing.assert_close(vel, (q_f - q_i)[:, None].expand_as(vel), rtol=0, atol=1e-12)
    assert acc.abs().max() < 1e-10


@pytest.mark.parametrize("k", [2, 3, 6])
def test_not_a_knot_reproduces_cubics(k):
    # p(t) = a + b t + c t^2 + e t^3 per coordinate; knots sampled from p
    g = torch.Generator().manual_seed(3)
    coef = torch.randn(4, 2, 3, generator=g, dtype=F64)  # (power, B, d)

    def p(t, der=0):
        t = t[None, :, None]
        c0, c1, c2, c3 = (c[:, None] for c in coef)
        if der == 0:
            return c0 + c1 * t + c2 * t**2 + c3 * t**3
        if der == 1:
            return c1 + 2 * c2 * t + 3 * c3 * t**2
        return 2 * c2 + 6 * c3 * t

    tk = knot_times(k)
    knots = p(tk)
    spline = CubicSpline(knots[:, 0], knots[:, -1], knots[:, 1:-1])
    t = torch.linspace(0, 1, 77, dtype=F64)
    torch.testing.assert_close(spline.positions(t), p(t), rtol=0, atol=1e-12)
    torch.testing.assert_close(spline.velocities(t), p(t, 1), rtol=0, atol=1e-11)
    torch.testing.assert_close(spline.accelerations(t), p(t, 2), rtol=0, atol=1e-10)


def test_one_control_point_is_the_parabola():
    q_i = torch.tensor([[0.0]], dtype=F64)
    c = torch.tensor([[[1.0]]], dtype=F64)
    q_f = torch.tensor([[0.0]], dtype=F64)
    spline = CubicSpline(q_i, q_f, c)
    t = torch.linspace(0, 1, 21, dtype=F64)
    torch.testing.assert_close(spline.positions(t)[0, :, 0], 4 * t * (1 - t), rtol=0, atol=1e-14)
    acc = spline.accelerations(t)[0, :, 0]
    torch.testing.assert_close(acc, torch.full_like(t, -8.0), rtol=0, atol=1e-12)


@pytest.mark.parametrize("k", [1, 2, 3, 10])
def test_matches_scipy_not_a_knot(k):
    scipy_interp = pytest.importorskip("scipy.interpolate")
    spline = _random_spline(b=1, k=k, d=2)
    tk = knot_times(k).numpy()
    ref = scipy_interp.CubicSpline(tk, spline.knots[0].numpy(), bc_type="not-a-knot")
    t = torch.linspace(0, 1, 64, dtype=F64)
    for der, fn in enumerate((spline.positions, spline.velocities, spline.accelerations)):
        np.testing.assert_allclose(fn(t)[0].numpy(), ref(t.numpy(), der), rtol=0, atol=1e-10)


def test_basis_properties_and_linearity():
    k = 5
    t = torch.rand(30, dtype=F64)
    a0, a1, a2 = spline_basis(k, t)
    assert a0.shape == a1.shape == a2.shape == (30, k + 2) and a0.dtype == F64
    torch.testing.assert_close(a0.sum(1), torch.ones(30, dtype=F64), rtol=0, atol=1e-13)
    assert a1.sum(1).abs().max() < 1e-11 and a2.sum(1).abs().max() < 1e-9
    spline = _random_spline(k=k)
    torch.testing.assert_close(spline.positions(t), a0 @ spline.knots, rtol=0, atol=1e-14)
    a0f, _, _ = spline_basis(k, t, dtype=torch.float32)
    assert a0f.dtype == torch.float32
    # list input and empty input
    assert spline_basis(k, [0.0, 0.5, 1.0])[0].shape == (3, k + 2)
    assert spline.positions(torch.zeros(0)).shape == (3, 0, 4)


def test_batch_equals_loop():
    spline = _random_spline(b=4, k=6, d=3)
    t = torch.linspace(0, 1, 25, dtype=F64)
    pos, vel, acc = spline.evaluate(t)
    for i in range(4):
        sl = slice(i, i + 1)
        one = CubicSpline(spline.q_i[sl], spline.q_f[sl], spline.control_points[sl])
        p1, v1, a1 = one.evaluate(t)
        torch.testing.assert_close(pos[i : i + 1], p1, rtol=0, atol=1e-14)
        torch.testing.assert_close(vel[i : i + 1], v1, rtol=0, atol=1e-13)
        torch.testing.assert_close(acc[i : i + 1], a1, rtol=0, atol=1e-12)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_dtype_preserved(dtype):
    spline = _random_spline(dtype=dtype)
    t = torch.linspace(0, 1, 11)  # float32 times work for either dtype
    for out in spline.evaluate(t):
        assert out.dtype == dtype and out.shape == (3, 11, 4)
    assert spline.dtype == dtype and spline.knot_times.dtype == dtype
    line = CubicSpline.from_endpoints(spline.q_i, spline.q_f, 3)
    assert line.control_points.dtype == dtype
    ends = line.positions(torch.tensor([0.0, 1.0]))
    assert torch.equal(ends[:, 0], spline.q_i) and torch.equal(ends[:, 1], spline.q_f)


def test_gradcheck_wrt_control_points():
    spline = _random_spline(b=2, k=3, d=2)
    t = torch.linspace(0, 1, 9, dtype=F64)
    c = spline.control_points.clone().requires_grad_(True)
    assert torch.autograd.gradcheck(lambda x: spline.with_control_points(x).positions(t), (c,))
    assert torch.autograd.gradcheck(lambda x: spline.with_control_points(x).velocities(t), (c,))
    q_i = spline.q_i.clone().requires_grad_(True)
    fn = lambda x: CubicSpline(x, spline.q_f, c.detach()).accelerations(t)  # noqa: E731
    assert torch.autograd.gradcheck(fn, (q_i,))


def test_optimiser_step_moves_control_points_only():
    q_i, q_f = torch.zeros(1, 2, dtype=F64), torch.ones(1, 2, dtype=F64)
    spline = CubicSpline.from_endpoints(q_i, q_f, 4)
    c = spline.control_points.clone().requires_grad_(True)
    t = torch.linspace(0, 1, 50, dtype=F64)
    target = torch.tensor([0.0, 1.0], dtype=F64)
    loss = ((spline.with_control_points(c).positions(t) - target) ** 2).sum()
    loss.backward()
    assert c.grad is not None and c.grad.abs().sum() > 0
    moved = spline.with_control_points(c.detach() - 0.01 * c.grad)
    ends = moved.positions(torch.tensor([0.0, 1.0]))[0]
    torch.testing.assert_close(ends, torch.cat([q_i, q_f]))


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------


def test_bad_num_control_points():
    q = torch.zeros(1, 2, dtype=F64)
    with pytest.raises(SolverError, match="K must be >= 1, got 0"):
        CubicSpline.from_endpoints(q, q, 0)
    with pytest.raises(SolverError, match="integer >= 1"):
        CubicSpline.from_endpoints(q, q, 2.5)
    with pytest.raises(SolverError, match="K must be >= 1"):
        spline_basis(0, torch.zeros(3))
    with pytest.raises(SolverError, match=r"shape \(B, K, d\) = \(1, K, 2\) with K >= 1"):
        CubicSpline(q, q, torch.zeros(1, 0, 2, dtype=F64))


def test_mismatched_shapes_dtypes():
    q2 = torch.zeros(2, 3, dtype=F64)
    with pytest.raises(SolverError, match="q_i and q_f must have the same shape"):
        CubicSpline.from_endpoints(q2, torch.zeros(2, 4, dtype=F64), 2)
    with pytest.raises(SolverError, match="q_i and q_f must have the same shape"):
        CubicSpline(q2, torch.zeros(1, 3, dtype=F64), torch.zeros(2, 2, 3, dtype=F64))
    with pytest.raises(SolverError, match=r"control_points must have shape .* = \(2, K, 3\)"):
        CubicSpline(q2, q2, torch.zeros(2, 2, 4, dtype=F64))
    with pytest.raises(SolverError, match=r"control_points must have shape .* = \(2, K, 3\)"):
        CubicSpline(q2, q2, torch.zeros(3, 2, 3, dtype=F64))
    with pytest.raises(SolverError, match=r"q_i must have shape \(B, d\), got shape \(3,\); add"):
        CubicSpline.from_endpoints(torch.zeros(3, dtype=F64), torch.zeros(3, dtype=F64), 2)
    with pytest.raises(SolverError, match="share one dtype"):
        CubicSpline(q2, q2, torch.zeros(2, 2, 3, dtype=torch.float32))
    with pytest.raises(SolverError, match="floating tensor"):
        CubicSpline.from_endpoints(torch.zeros(2, 3, dtype=torch.long), q2, 2)
    with pytest.raises(SolverError, match="NaN or inf"):
        CubicSpline.from_endpoints(torch.full((2, 3), float("nan"), dtype=F64), q2, 2)
    with pytest.raises(SolverError, match="must be a torch tensor"):
        CubicSpline.from_endpoints([[0.0]], [[1.0]], 2)


def test_bad_times():
    spline = _random_spline()
    with pytest.raises(SolverError, match=r"must lie in \[0, 1\], got range \[-0.1, 0.5\]"):
        spline.positions(torch.tensor([-0.1, 0.5]))
    with pytest.raises(SolverError, match=r"must lie in \[0, 1\]"):
        spline.velocities(torch.tensor([1.0 + 1e-12], dtype=F64))
    with pytest.raises(SolverError, match=r"shape \(N,\), got shape \(2, 2\)"):
        spline.accelerations(torch.zeros(2, 2))
    with pytest.raises(SolverError, match=r"shape \(N,\), got shape \(\)"):
        spline.positions(torch.tensor(0.5))
    with pytest.raises(SolverError, match="NaN or inf"):
        spline_basis(3, torch.tensor([0.2, float("nan")]))


def test_problem_index_is_checked():
    spline = CubicSpline.from_endpoints(
        torch.zeros(2, 3, dtype=torch.float64), torch.ones(2, 3, dtype=torch.float64), 2
    )
    assert torch.equal(spline.problem(-1).q_f, spline.q_f[1:])
    for bad in (2, -3, 0.5):
        with pytest.raises(SolverError, match="out of range for a batch of 2"):
            spline.problem(bad)
