"""Time parameterisation: rate, end points, constant metric speed, velocity-limit ratio."""

import pytest
import torch

from geodesic_transfer.errors import SolverError
from geodesic_transfer.geodesics.bvp import solve_geodesic
from geodesic_transfer.geodesics.timing import time_parameterize
from geodesic_transfer.metrics import KineticEnergyMetric
from geodesic_transfer.robot.planar import planar_arm


@pytest.fixture(scope="module")
def solved():
    arm = planar_arm()
    metric = KineticEnergyMetric(arm)
    sol = solve_geodesic(
        metric, torch.tensor([[0.2, -1.0]], dtype=torch.float64), torch.tensor([[1.5, 1.2]], dtype=torch.float64)
    )
    return arm, metric, sol


def test_rate_end_points_and_derivatives(solved):
    arm, metric, sol = solved
    timed = time_parameterize(sol.spline, duration=2.0, rate=100.0)
    assert timed.times.shape == (201,) and float(timed.times[-1]) == pytest.approx(2.0)
    assert torch.allclose(timed.positions[0, 0], sol.spline.q_i[0])
    assert torch.allclose(timed.positions[0, -1], sol.spline.q_f[0])
    fd = torch.gradient(timed.positions[0], spacing=(timed.times,), dim=0)[0]
    assert (fd[1:-1] - timed.velocities[0, 1:-1]).abs().max() < 1e-3
    # the velocity-limit ratio scales with 1/duration
    slow = time_parameterize(sol.spline, duration=4.0, rate=100.0)
    ratio = timed.velocity_limit_ratio(arm.velocity_limits)
    assert float(slow.velocity_limit_ratio(arm.velocity_limits)) == pytest.approx(float(ratio) / 2, rel=1e-9)


def test_arclength_reparameterisation_has_constant_metric_speed(solved):
    _, metric, sol = solved
    timed = time_parameterize(sol.spline, duration=1.5, rate=200.0, metric=metric, reparameterize="arclength")
    speed = metric.norm(timed.positions[0], timed.velocities[0])
    # dtau/dt = (L / T) / |zeta'(tau)|_G: constant at every sample, the end points included
    assert float((speed.max() - speed.min()) / speed.mean()) < 1e-12
    interior = speed[2:-2]
    spline_speed = metric.norm(*(x[0] for x in sol.spline.evaluate(torch.linspace(0, 1, 301, dtype=torch.float64))[:2]))
    spline_spread = float((spline_speed.max() - spline_speed.min()) / spline_speed.mean())
    arclength_spread = float((interior.max() - interior.min()) / interior.mean())
    print(f"\nmetric-speed spread: spline parameter {spline_spread:.3%}, arclength {arclength_spread:.3%}")
    assert arclength_spread < spline_spread / 10  # measured: < 1e-13 against 3.5 %


def test_bad_timing_input(solved):
    _, metric, sol = solved
    with pytest.raises(SolverError, match="must be > 0"):
        time_parameterize(sol.spline, duration=0.0, rate=100.0)
    with pytest.raises(SolverError, match="needs the metric"):
        time_parameterize(sol.spline, duration=1.0, rate=100.0, reparameterize="arclength")


@pytest.mark.parametrize("duration, rate", [(1.0, 3.3), (2.0, 0.7), (2.0, 100.0), (0.004, 100.0)])
def test_samples_are_one_over_rate_apart_up_to_the_end_point(solved, duration, rate):
    """The requested rate is kept: samples 1/rate apart from 0, then the end point (a last,
    shorter step when the duration is not a multiple of 1/rate)."""
    _, _, sol = solved
    times = time_parameterize(sol.spline, duration=duration, rate=rate).times
    steps = torch.diff(times)
    assert float(times[0]) == 0.0 and float(times[-1]) == duration
    assert torch.allclose(steps[:-1], torch.full_like(steps[:-1], 1.0 / rate), rtol=1e-12)
    assert 0 < float(steps[-1]) <= 1.0 / rate + 1e-12
