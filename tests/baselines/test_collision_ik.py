"""The CollisionIK baseline: its residuals are the documented weighted sum, its Jacobian is
exact, it tracks a reachable hand path, and its collision term keeps the arm off an obstacle."""

import pytest
import torch

from geodesic_transfer.baselines.collision_ik import CollisionIKWeights, _WaypointProblem, solve_collision_ik
from geodesic_transfer.collision.obstacles import base_from_world
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider
from geodesic_transfer.robot.registry import load_robot


@pytest.fixture(scope="module")
def arm():
    return load_robot("armar6", "right")


@pytest.fixture(scope="module")
def q_home(arm):
    return torch.tensor([0.6, 0.3, -0.1, 0.2, 0.1, -0.6, 0.5, -1.2], dtype=torch.float64)


def _objective(arm, providers, w, q, target, q_prev):
    """The module docstring's weighted sum, written out independently."""
    p1, p2, p3 = q_prev[-1], q_prev[-2], q_prev[-3]
    x = arm.link_pose(q)[:3, 3]
    cost = w.end_effector * (x - target).pow(2).sum()
    cost = cost + w.velocity * (q - p1).pow(2).sum() + w.acceleration * (q - 2 * p1 + p2).pow(2).sum()
    cost = cost + w.jerk * (q - 3 * p1 + 3 * p2 - p3).pow(2).sum()
    for p in providers:
        d = p.signed_distances(q[None])[0]
        cost = cost + w.collision * (torch.relu(w.collision_margin - d) / w.collision_margin).pow(2).sum()
    margin = torch.minimum(q - arm.lower, arm.upper - q)
    return cost + w.joint_limits * (torch.relu(w.limit_margin - margin) / w.limit_margin).pow(2).sum()


def test_residuals_are_the_objective_with_exact_jacobian(arm, q_home):
    w = CollisionIKWeights()
    hand = arm.link_pose(q_home)[:3, 3]
    # an obstacle sphere 9 cm above the hand (given in the world frame), so that collision
    # residuals are active
    T_wb = torch.linalg.inv(base_from_world(arm))
    center = T_wb[:3, :3] @ hand + T_wb[:3, 3] + torch.tensor([0.0, 0.0, 0.09], dtype=torch.float64)
    providers = [
        SelfCollisionProvider(arm),
        ObstacleProvider(arm, obstacles=[{"type": "sphere", "center": center.tolist(), "radius": 0.05}]),
    ]
    problem = _WaypointProblem(arm, providers, w)
    q_prev = [q_home - 0.02, q_home - 0.01, q_home]
    q = q_home + torch.tensor([0.01, -0.02, 0.03, 0.0, 0.01, 0.02, -0.01, 0.0], dtype=torch.float64)
    target = hand + 0.03
    r, J = problem.residuals(q, target, q_prev)
    assert float(providers[1].signed_distances(q[None]).min()) < w.collision_margin  # active term
    assert float(r @ r) == pytest.approx(float(_objective(arm, providers, w, q, target, q_prev)), rel=1e-12)
    # Jacobian against central differences of the residual vector (same active set)
    eps = 1e-6
    for i in range(arm.dof):
        e = torch.zeros(arm.dof, dtype=torch.float64)
        e[i] = eps
        r_p, _ = problem.residuals(q + e, target, q_prev)
        r_m, _ = problem.residuals(q - e, target, q_prev)
        assert r_p.shape == r.shape and r_m.shape == r.shape
        assert torch.allclose((r_p - r_m) / (2 * eps), J[:, i], atol=1e-6)


def test_tracks_a_reachable_hand_path(arm, q_home):
    q_goal = q_home + torch.tensor([0.2, 0.15, 0.1, 0.1, 0.0, 0.1, 0.0, 0.1], dtype=torch.float64)
    s = torch.linspace(0, 1, 101, dtype=torch.float64)[:, None]
    targets = arm.link_pose((1 - s) * q_home + s * q_goal)[:, :3, 3]
    q = solve_collision_ik(arm, q_home, targets)
    error = (arm.link_pose(q)[:, :3, 3] - targets).norm(dim=-1)
    assert float(error.max()) < 5e-3  # the smoothness terms lag a little behind
    assert float(error[-1]) < 1e-3
    assert bool(((q >= arm.lower) & (q <= arm.upper)).all())


def _through_a_sphere(arm, q_home):
    """Hand targets (101, 3) of a joint-space line from q_home and a sphere on their middle
    (radius 4 cm) that the start clears by 2.7 cm, within the 5 cm collision margin."""
    q_goal = q_home + torch.tensor([0.6, 0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0], dtype=torch.float64)
    s = torch.linspace(0, 1, 101, dtype=torch.float64)[:, None]
    targets = arm.link_pose((1 - s) * q_home + s * q_goal)[:, :3, 3]
    T_wb = torch.linalg.inv(base_from_world(arm))
    middle = T_wb[:3, :3] @ targets[50] + T_wb[:3, 3]
    obstacle = ObstacleProvider(arm, obstacles=[{"type": "sphere", "center": middle.tolist(), "radius": 0.04}])
    return targets, obstacle


def test_collision_term_keeps_the_arm_off_an_obstacle(arm, q_home):
    targets, obstacle = _through_a_sphere(arm, q_home)
    assert float(obstacle.signed_distances(q_home[None]).min()) > 0.0  # the start is clear
    free = solve_collision_ik(arm, q_home, targets)
    careful = solve_collision_ik(arm, q_home, targets, providers=(obstacle,))
    assert float(obstacle.signed_distances(free).min()) < -0.05  # tracking alone goes through it (-0.11 m)
    assert float(obstacle.signed_distances(careful).min()) > 0.0  # the collision term keeps it out


def test_the_trajectory_starts_at_the_start_configuration(arm, q_home):
    """Row 0 is q_start exactly, also where the waypoint solve at the start would move the arm
    (the start lies within the collision margin): the robot is there at t = 0, so a moved
    first row would be a jump that the scores do not see."""
    targets, obstacle = _through_a_sphere(arm, q_home)
    start_distance = float(obstacle.signed_distances(q_home[None]).min())
    assert 0.0 < start_distance < CollisionIKWeights().collision_margin  # the collision term is active
    moved = _WaypointProblem(arm, [obstacle], CollisionIKWeights()).solve(targets[0], [q_home] * 3)
    assert float((moved - q_home).abs().max()) > 1e-3  # solving waypoint 0 would move the arm
    q = solve_collision_ik(arm, q_home, targets, providers=(obstacle,))
    assert q.shape == (101, arm.dof) and torch.equal(q[0], q_home)
