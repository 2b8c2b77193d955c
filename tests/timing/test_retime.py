"""TOPP-RA retiming: the path is kept, the limits hold, boundaries are at rest, bad input is refused."""

import numpy as np
import pytest
import torch

from geodesic_transfer.errors import SolverError, TimingError
from geodesic_transfer.geodesics.spline import CubicSpline
from geodesic_transfer.robot.inverse_dynamics import InverseDynamics
from geodesic_transfer.robot.model import RobotArm
from geodesic_transfer.robot.planar import planar_arm, planar_arm_urdf
from geodesic_transfer.robot.urdf import parse_urdf
from geodesic_transfer.timing import limit_ratios, limits_for, retime_geodesics, retime_path, toppra_path

RATE = 200.0


@pytest.fixture(scope="module")
def arm():
    return planar_arm()


def _knots(G: int = 2, K: int = 4, seed: int = 0) -> torch.Tensor:
    """G consecutive bent paths of the planar arm, (G, K+2, 2)."""
    g = torch.Generator().manual_seed(seed)
    keys = torch.tensor([[0.0, 0.3], [1.2, -0.8], [0.4, 1.1], [-0.5, 0.2]], dtype=torch.float64)[: G + 1]
    spline = CubicSpline.from_endpoints(keys[:-1], keys[1:], K)
    bent = spline.control_points + 0.15 * torch.randn(spline.control_points.shape, generator=g, dtype=torch.float64)
    return spline.with_control_points(bent).knots


def _distance_to_polyline(x: torch.Tensor, curve: torch.Tensor) -> torch.Tensor:
    """Distance of points x (N, d) to the polyline through curve (M, d) (its chords)."""
    a, b = curve[:-1], curve[1:]
    ab = b - a
    w = (((x[:, None] - a[None]) * ab[None]).sum(-1) / (ab * ab).sum(-1).clamp(min=1e-300)).clamp(0, 1)
    return torch.linalg.norm(x[:, None] - (a[None] + w[..., None] * ab[None]), dim=-1).min(-1).values


@pytest.mark.parametrize("K", [1, 2, 6])
def test_toppra_path_is_the_project_spline(K):
    knots = _knots(1, K)[0]
    spline = CubicSpline(knots[None, 0], knots[None, -1], knots[None, 1:-1])
    s = torch.linspace(0.0, 1.0, 37, dtype=torch.float64)
    path = toppra_path(knots)
    for order, ours in enumerate(spline.evaluate(s)):
        assert np.abs(path(s.numpy(), order) - ours[0].numpy()).max() < 1e-10


def test_retimed_trajectory_keeps_the_path_and_the_limits(arm):
    knots = _knots()
    limits = limits_for(arm, acceleration=4.0)
    ex = retime_geodesics(arm, knots, limits, RATE)
    ratios = limit_ratios(ex.qd, ex.qdd, ex.torque, limits)
    assert max(ratios.values()) <= 1.001
    assert max(ratios.values()) > 0.9  # time-optimal: some limit is reached
    # every sample lies on its geodesic (dense samples of the spline, nearest point)
    s = torch.linspace(0.0, 1.0, 20001, dtype=torch.float64)
    for g in range(len(knots)):
        curve = CubicSpline(knots[g : g + 1, 0], knots[g : g + 1, -1], knots[g : g + 1, 1:-1]).positions(s)[0]
        end = int(ex.segment_start[g + 1]) + 1 if g + 1 < len(knots) else len(ex.q)
        samples = ex.q[int(ex.segment_start[g]) : end]
        assert _distance_to_polyline(samples, curve).max() < 1e-7
    # at rest at the start, at each key pose and at the end: velocity-continuous
    for i in [0, *ex.segment_start[1:].tolist(), len(ex.q) - 1]:
        assert ex.qd[i].abs().max() < 1e-9
    jumps = (torch.diff(ex.qd, dim=0).abs() / torch.diff(ex.times)[:, None]).max(0).values
    assert bool((jumps <= limits.acceleration * 1.001).all())
    assert torch.allclose(ex.segment_durations.sum(), ex.times[-1])
    # the torque is the inverse dynamics of the samples
    assert torch.allclose(ex.torque, InverseDynamics(arm)(ex.q, ex.qd, ex.qdd), atol=1e-12)


def test_stopping_costs_time_against_free_boundaries(arm):
    knots = _knots()
    limits = limits_for(arm, acceleration=4.0)
    stop = retime_geodesics(arm, knots, limits, RATE)
    free = retime_geodesics(arm, knots, limits, RATE, boundary="free")
    assert free.duration < stop.duration
    assert max(limit_ratios(free.qd, free.qdd, free.torque, limits).values()) <= 1.001


def test_torque_limits_slow_the_trajectory(arm):
    knots = _knots(1)
    loose = limits_for(arm, acceleration=4.0)
    tight = limits_for(arm, acceleration=4.0, effort=[2.0, 1.0])
    ex = retime_geodesics(arm, knots, tight, RATE)
    ratios = limit_ratios(ex.qd, ex.qdd, ex.torque, tight)
    assert 0.95 < ratios["torque_limit_ratio"] <= 1.001
    assert ex.duration > retime_geodesics(arm, knots, loose, RATE).duration


def test_limits_must_be_positive_and_given(arm):
    with pytest.raises(TimingError, match="acceleration limit of joint 'joint2' is 0.0; limits must be finite and > 0"):
        limits_for(arm, acceleration=[1.0, 0.0])
    with pytest.raises(TimingError, match="acceleration limit of joint 'joint1' is -2.0"):
        limits_for(arm, acceleration=-2.0)
    with pytest.raises(TimingError, match="effort limit of joint 'joint1' is 0.0"):
        limits_for(arm, acceleration=1.0, effort=[0.0, 1.0])
    with pytest.raises(TimingError, match="robot 'planar' has no default acceleration limits"):
        limits_for(arm)
    text = planar_arm_urdf().replace(' effort="10"', "", 1)
    no_effort = RobotArm(parse_urdf(text, source="<test>"), "base", "tip", robot="planar", arm="2dof")
    with pytest.raises(TimingError, match="joint1 have no effort limit in the URDF"):
        limits_for(no_effort, acceleration=1.0)
    free = limits_for(no_effort, acceleration=1.0, effort="ignore")  # the documented way out
    assert not free.constrains_torque


def test_infeasible_start_velocity_is_refused(arm):
    knots = _knots(1)[0]
    limits = limits_for(arm, acceleration=4.0)
    dynamics = InverseDynamics(arm)
    tangent = torch.as_tensor(toppra_path(knots)(np.array([0.0]), 1)[0])
    slow = retime_path(knots, limits, dynamics, start_velocity=0.1 * tangent / tangent.abs().max())
    assert slow.duration > 0
    with pytest.raises(SolverError, match="the start velocity is infeasible"):
        retime_path(knots, limits, dynamics, start_velocity=50.0 * tangent)
    with pytest.raises(TimingError, match="does not point forward along the path"):
        retime_path(knots, limits, dynamics, start_velocity=torch.tensor([1.0, -1.0]) * tangent.flip(0))


def test_bad_rate_and_boundary(arm):
    limits = limits_for(arm, acceleration=4.0)
    with pytest.raises(TimingError, match="rate must be finite and > 0"):
        retime_geodesics(arm, _knots(1), limits, 0.0)
    with pytest.raises(TimingError, match="boundary must be one of stop, free"):
        retime_geodesics(arm, _knots(1), limits, RATE, boundary="blend")
