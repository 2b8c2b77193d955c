"""The library's public calls refuse what would give a silently wrong answer (an indefinite
metric called a geodesic, integer joint values truncating limits, another arm's distances,
gradients through the integrators that miss a term) and take plain arrays where a tensor is
natural; found by a review that used the API as a researcher would."""

import numpy as np
import pytest
import torch

from geodesic_transfer.errors import CollisionModelError, ConfigurationError, MetricError, SolverError
from geodesic_transfer.geodesics.bvp import SolverSettings, solve_geodesic
from geodesic_transfer.geodesics.ivp import integrate_adaptive, integrate_rk4
from geodesic_transfer.metrics import JointLimitMetric, KineticEnergyMetric, make_barrier
from geodesic_transfer.metrics.regions import ConfigurationSpaceBall
from geodesic_transfer.robot.registry import load_robot

START = [0.642, 0.286, -0.085, 0.157, 0.095, -0.617, 0.542, -1.295]
GOAL = [1.296, 1.529, -0.14, -0.353, 1.873, -0.12, 0.333, 0.836]


@pytest.fixture(scope="module")
def arm():
    return load_robot("armar6", "right")


def test_an_indefinite_metric_gives_no_successful_geodesic(arm):
    """-sigma log(d) is negative for margins above 1 rad, and most ARMAR-6 joint ranges are
    wider: M + G_joint(log) is indefinite, the energy unbounded below (it used to end at
    E = -32.5 and report success). The same problem with the inverse barrier succeeds."""
    start, goal = torch.tensor([START], dtype=torch.float64), torch.tensor([GOAL], dtype=torch.float64)
    for kind, ok in (("log", False), ("inv", True)):
        metric = KineticEnergyMetric(arm) + JointLimitMetric(arm.lower, arm.upper, make_barrier(kind, sigma=1.0), 1e-3)
        solution = solve_geodesic(metric, start, goal)
        assert bool(solution.success[0]) is ok, kind
    assert float(solution.energy[0]) > 0
    log = KineticEnergyMetric(arm) + JointLimitMetric(arm.lower, arm.upper, make_barrier("log", sigma=1.0), 1e-3)
    bad = solve_geodesic(log, start, goal)
    assert "the metric is not positive definite at 32 of the 32 energy samples" in bad.reasons[0]
    # with an influence distance (zero from d0 = 1 rad on) the log barrier is positive: it succeeds
    cut = JointLimitMetric(arm.lower, arm.upper, make_barrier("log", sigma=1.0, d0=1.0), 1e-3)
    assert bool(solve_geodesic(KineticEnergyMetric(arm) + cut, start, goal).success[0])


def test_integer_joint_values_are_refused_not_truncated(arm):
    joint_limits = JointLimitMetric(arm.lower, arm.upper, make_barrier("inv", sigma=1.0), floor=1e-3)
    ball = ConfigurationSpaceBall(torch.zeros(8), torch.tensor([0.5]), make_barrier("inv", sigma=1.0))
    q = torch.zeros(1, 8, dtype=torch.long)
    for call in (lambda: joint_limits(q), lambda: ball.region_geometry(q), lambda: joint_limits.margins(q)):
        with pytest.raises(ConfigurationError, match="q has dtype torch.int64; pass a floating-point torch tensor"):
            call()
    value = float(joint_limits(q.double()).diagonal(dim1=-2, dim2=-1)[0, 0])
    assert value == pytest.approx(2 / float(arm.upper[0]))  # 1/d at both limits of t12, 1.396 rad away


def test_a_provider_of_another_arm_is_refused(arm):
    from geodesic_transfer.collision.providers import ObstacleProvider
    from geodesic_transfer.metrics.task_space import TaskSpaceRegionMetric

    right = ObstacleProvider(arm, obstacles=[{"type": "sphere", "center": [0.6, -0.3, 1.0], "radius": 0.1}])
    left = load_robot("armar6", "left")
    with pytest.raises(MetricError, match="built for armar6/right, the metric for armar6/left"):
        TaskSpaceRegionMetric(left, right, make_barrier("inv", sigma=1.0))
    TaskSpaceRegionMetric(load_robot("armar6", "right"), right, make_barrier("inv", sigma=1.0))  # same arm, reloaded


def test_the_held_arm_must_be_within_its_limits(arm):
    from geodesic_transfer.collision.providers import SelfCollisionProvider

    with pytest.raises(
        CollisionModelError,
        match=r"other_arm_q\[0\] = 10.0 is outside the limits \[-1.3962634016, 1.3962634016\]",
    ):
        SelfCollisionProvider(arm, other_arm_q=[10.0] * 8)


def test_the_integrators_return_values_without_a_misleading_gradient(arm):
    """The geodesic acceleration carries no gradient, so autograd through the integration
    missed its dependence on q and qd; the results are now plain values."""
    metric = KineticEnergyMetric(arm)
    q0 = torch.tensor([START], dtype=torch.float64)
    qd0 = torch.ones(1, 8, dtype=torch.float64, requires_grad=True)
    for run in (integrate_rk4(metric, q0, qd0, 0.1, 4), integrate_adaptive(metric, q0, qd0, 0.1)):
        assert not run.positions.requires_grad and not run.velocities.requires_grad
    with pytest.raises(SolverError, match="steps must be an integer >= 1, got 2.5"):
        integrate_rk4(metric, q0, qd0, 0.1, 2.5)
    with pytest.raises(SolverError, match="duration must be a finite number > 0"):
        integrate_rk4(metric, q0, qd0, float("inf"))
    with pytest.raises(SolverError, match=r"B >= 1"):
        integrate_adaptive(metric, q0[:0], qd0[:0].detach())
    with pytest.raises(ConfigurationError, match="qd contains NaN or inf"):
        metric.geodesic_acceleration(q0, torch.full((1, 8), float("nan"), dtype=torch.float64))


def test_solver_settings_and_inputs_are_checked(arm):
    for bad, message in (
        (dict(guard_margin=-0.002), "guard_margin must be a finite number >= 0"),
        (dict(stall_tolerance=float("nan")), "stall_tolerance must be a finite number >= 0"),
        (dict(gradient_tolerance="1e-8"), "gradient_tolerance must be a finite number >= 0"),
        (dict(max_iterations=True), "max_iterations must be an integer >= 1, got True"),
        (dict(initial_perturbation=float("nan")), "initial_perturbation must be a finite number"),
    ):
        with pytest.raises(SolverError, match=message):
            SolverSettings(**bad)
    metric = KineticEnergyMetric(arm)
    with pytest.raises(SolverError, match="metric must be a Metric"):
        solve_geodesic(None, START, GOAL)
    with pytest.raises(SolverError, match="settings must be a SolverSettings, got dict"):
        solve_geodesic(metric, START, GOAL, {"num_samples": 16})
    with pytest.raises(SolverError, match="initial_control_points contains NaN or inf"):
        solve_geodesic(metric, START, GOAL, initial_control_points=np.full((1, 6, 8), np.nan))
    # lists and arrays are joint values like tensors: the same solve
    as_tensor = solve_geodesic(
        metric, torch.tensor([START], dtype=torch.float64), torch.tensor([GOAL], dtype=torch.float64)
    )
    as_list = solve_geodesic(metric, START, np.array(GOAL))
    assert torch.equal(as_list.spline.control_points, as_tensor.spline.control_points)


def test_common_slips_in_robot_and_obstacle_arguments_get_a_fix(arm):
    from geodesic_transfer.collision.obstacles import SphereObstacle
    from geodesic_transfer.collision.providers import ObstacleProvider
    from geodesic_transfer.errors import RobotModelError

    with pytest.raises(RobotModelError, match=r"limits\['arm_t12_joint_r1'\] = 1.0: give two numbers \(lower, upper\)"):
        load_robot("armar6", "right", limits={"arm_t12_joint_r1": 1.0})
    with pytest.raises(CollisionModelError, match="got one SphereObstacle: pass \\[obstacle\\]"):
        ObstacleProvider(arm, obstacles=SphereObstacle([1.0, 0.0, 1.0], 0.1))
    with pytest.raises(CollisionModelError, match="got the string 'arm_t45_r1': pass \\['arm_t45_r1'\\]"):
        ObstacleProvider(arm, obstacles=[], links="arm_t45_r1")


def test_the_definiteness_check_takes_autograd_metrics_and_huge_barriers(arm):
    """The check evaluates G with gradients enabled, as the energy does (a metric that
    differentiates inside used to crash after the whole solve), and judges eigenvalues
    relative to the largest: M + b u u^T with b near 1e17 (a sample near a region, at the
    default floor) is positive definite and not flagged, although Cholesky fails there."""
    from geodesic_transfer.geodesics.bvp import _indefinite_samples
    from geodesic_transfer.geodesics.spline import CubicSpline
    from geodesic_transfer.metrics.base import FunctionMetric

    def pullback(q):  # G = J^T J + I of the embedding q -> sin(q), by autograd
        with torch.enable_grad():
            y = torch.sin(q).sum(0)
            rows = [torch.autograd.grad(y[i], q, create_graph=True)[0] for i in range(q.shape[-1])]
        J = torch.stack(rows, -2)  # (B, d, d), diagonal
        return J.transpose(-1, -2) @ J + torch.eye(q.shape[-1], dtype=q.dtype)

    metric = FunctionMetric(8, pullback)
    solution = solve_geodesic(metric, START, GOAL)
    assert bool(solution.success[0]) and solution.reasons[0].startswith("converged")
    ball = ConfigurationSpaceBall(torch.tensor(START) + 0.3, torch.tensor([0.25]), make_barrier("inv", sigma=1.0))
    through = KineticEnergyMetric(arm) + ball
    line = CubicSpline.from_endpoints(torch.tensor([START]).double(), torch.tensor([START]).double() + 0.6, 6)
    q = line.positions(torch.linspace(0, 1, 101, dtype=torch.float64))[0]
    G = through.metric_tensor(q)
    assert int((torch.linalg.cholesky_ex(G)[1] > 0).sum()) > 0  # Cholesky round-off fails
    assert _indefinite_samples(through, line, 32) == {}


def test_an_integration_cannot_start_inside_a_strict_region(arm):
    metric = KineticEnergyMetric(arm) + JointLimitMetric(arm.lower, arm.upper, make_barrier("inv", sigma=1.0), 1e-3)
    beyond = torch.tensor([[3.0] + START[1:]], dtype=torch.float64)  # t12 beyond its 1.396 rad limit
    with pytest.raises(SolverError, match=r"q0 of problem\(s\) \[0\] is inside a 'joint_limits' region"):
        integrate_rk4(metric, beyond, torch.zeros(1, 8, dtype=torch.float64), 0.1, 2)
    run = integrate_rk4(
        metric, torch.tensor([START], dtype=torch.float64), torch.zeros(1, 8, dtype=torch.float64), 0.1, 2
    )
    assert torch.equal(run.positions[0, -1], torch.tensor(START, dtype=torch.float64))  # at rest it stays
