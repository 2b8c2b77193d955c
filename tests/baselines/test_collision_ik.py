"""The CollisionIK baseline: its residuals are the documented weighted sum of groove losses, its
Jacobian is exact (orientation included), it tracks a reachable hand path, its collision term
keeps the arm off an obstacle, and its detours reach a goal behind one."""

import math

import pytest
import torch

from geodesic_transfer.baselines.collision_ik import (
    CollisionIKWeights,
    _along,
    _WaypointProblem,
    orientations_between,
    plan_collision_ik,
    solve_collision_ik,
)
from geodesic_transfer.collision.obstacles import base_from_world
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider
from geodesic_transfer.robot.registry import load_robot


@pytest.fixture(scope="module")
def arm():
    return load_robot("armar6", "right")


@pytest.fixture(scope="module")
def q_home(arm):
    return torch.tensor([0.6, 0.3, -0.1, 0.2, 0.1, -0.6, 0.5, -1.2], dtype=torch.float64)


def _groove(x, w):
    """RelaxedIK's groove loss -exp(-x^2 / (2 c^2)) + f x^2, shifted by 1."""
    return 1 - torch.exp(-(x**2) / (2 * w.groove_width**2)) + w.groove_quadratic * x**2


def _angle(R_target, R):
    return torch.arccos(((torch.trace(R_target @ R.T) - 1) / 2).clamp(-1, 1))


def _objective(arm, providers, w, q, target, q_prev, R_target=None):
    """The module docstring's weighted sum, written out independently."""
    p1, p2, p3 = q_prev[-1], q_prev[-2], q_prev[-3]
    T = arm.link_pose(q)
    cost = w.position * _groove((T[:3, 3] - target).norm(), w)
    if R_target is not None:
        cost = cost + w.orientation * _groove(_angle(R_target, T[:3, :3]), w)
    cost = cost + w.velocity * _groove((q - p1).norm(), w) + w.acceleration * _groove((q - 2 * p1 + p2).norm(), w)
    cost = cost + w.jerk * _groove((q - 3 * p1 + 3 * p2 - p3).norm(), w)
    for p in providers:
        d = p.signed_distances(q[None])[0]
        cost = cost + w.collision * (torch.relu(w.collision_margin - d) / w.collision_margin).pow(2).sum()
    margin = torch.minimum(q - arm.lower, arm.upper - q)
    return cost + w.joint_limits * (torch.relu(w.limit_margin - margin) / w.limit_margin).pow(2).sum()


@pytest.mark.parametrize("with_orientation", [False, True])
def test_residuals_are_the_objective_with_exact_jacobian(arm, q_home, with_orientation):
    w = CollisionIKWeights(orientation=0.3)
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
    R_target = None
    if with_orientation:  # the hand's own orientation turned by 0.4 rad about a tilted axis
        axis = torch.tensor([0.3, -0.5, 0.8], dtype=torch.float64)
        turn = orientations_between(
            torch.stack([torch.eye(3, dtype=torch.float64), _rotation(0.4 * axis / axis.norm())]),
            torch.tensor([0.0, 1.0], dtype=torch.float64),
            torch.tensor([1.0], dtype=torch.float64),
        )[0]
        R_target = turn @ arm.link_pose(q_home)[:3, :3]
    r, J = problem.residuals(q, target, q_prev, R_target)
    assert float(providers[1].signed_distances(q[None]).min()) < w.collision_margin  # active term
    want = _objective(arm, providers, w, q, target, q_prev, R_target)
    assert float(r @ r) == pytest.approx(float(want), rel=1e-12)
    # Jacobian against central differences of the residual vector (same active set)
    eps = 1e-6
    for i in range(arm.dof):
        e = torch.zeros(arm.dof, dtype=torch.float64)
        e[i] = eps
        r_p, _ = problem.residuals(q + e, target, q_prev, R_target)
        r_m, _ = problem.residuals(q - e, target, q_prev, R_target)
        assert r_p.shape == r.shape and r_m.shape == r.shape
        assert torch.allclose((r_p - r_m) / (2 * eps), J[:, i], atol=1e-6)


def _rotation(v):
    """exp([v]x), written out with Rodrigues' formula."""
    angle = v.norm()
    if float(angle) == 0.0:
        return torch.eye(3, dtype=torch.float64)
    k = v / angle
    K = torch.tensor([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]], dtype=torch.float64)
    return torch.eye(3, dtype=torch.float64) + torch.sin(angle) * K + (1 - torch.cos(angle)) * K @ K


def test_orientations_between_is_slerp():
    axis = torch.tensor([0.0, 0.6, 0.8], dtype=torch.float64)
    R0 = _rotation(torch.tensor([0.2, -0.1, 0.3], dtype=torch.float64))
    R1 = _rotation(1.2 * axis) @ R0
    at = torch.tensor([-1.0, 0.0, 0.25, 0.5, 1.0, 2.0], dtype=torch.float64)
    got = orientations_between(torch.stack([R0, R1]), torch.tensor([0.0, 1.0], dtype=torch.float64), at)
    for t, R in zip(at.clamp(0, 1), got, strict=True):  # held outside the key times
        assert torch.allclose(R, _rotation(float(t) * 1.2 * axis) @ R0, atol=1e-12)
    assert torch.allclose(got[0], R0, atol=1e-12) and torch.allclose(got[-1], R1, atol=1e-12)


def test_tracks_an_orientation_goal(arm, q_home):
    """Orientation targets of a joint-space line are followed with the default weights: the
    hand ends within 10 degrees (8.0) and 5 mm (3.8), half as far turned as without the
    orientation goal (16.9 degrees)."""
    q_goal = q_home + torch.tensor([0.2, 0.15, 0.1, 0.1, 0.0, 0.1, 0.3, 0.3], dtype=torch.float64)
    s = torch.linspace(0, 1, 101, dtype=torch.float64)[:, None]
    poses = arm.link_pose((1 - s) * q_home + s * q_goal)
    w = CollisionIKWeights()
    q = solve_collision_ik(arm, q_home, poses[:, :3, 3], weights=w, orientation_targets=poses[:, :3, :3])
    end = arm.link_pose(q[-1])
    free = arm.link_pose(solve_collision_ik(arm, q_home, poses[:, :3, 3])[-1])
    assert float(_angle(poses[-1, :3, :3], end[:3, :3])) < math.radians(10.0)
    assert float((end[:3, 3] - poses[-1, :3, 3]).norm()) < 5e-3
    assert float(_angle(poses[-1, :3, :3], free[:3, :3])) > 2 * float(_angle(poses[-1, :3, :3], end[:3, :3]))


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


def test_speed_limit_bounds_each_step(arm, q_home):
    """With dt, no joint moves faster than speed_limit x its velocity limit between waypoints."""
    q_goal = q_home + torch.tensor([0.6, 0.4, 0.3, 0.3, 0.0, 0.3, 0.0, 0.3], dtype=torch.float64)
    s = torch.linspace(0, 1, 21, dtype=torch.float64)[:, None]
    targets = arm.link_pose((1 - s) * q_home + s * q_goal)[:, :3, 3]
    w = CollisionIKWeights(speed_limit=1.0)
    q = solve_collision_ik(arm, q_home, targets, weights=w, dt=0.01)
    steps = (q[1:] - q[:-1]).abs()
    assert bool((steps <= arm.velocity_limits * 0.01 + 1e-12).all())
    assert float((arm.link_pose(q[-1])[:3, 3] - targets[-1]).norm()) > 0.05  # it lags: the bound acts


def test_along_keeps_the_progress_on_a_route():
    targets = torch.tensor([[0.0, 0, 0], [0.25, 0, 0], [1.0, 0, 0]], dtype=torch.float64)
    route = torch.tensor([[0.0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0]], dtype=torch.float64)
    got = _along(route, targets)
    assert torch.allclose(got, torch.tensor([[0.0, 0, 0], [0, 0.75, 0], [1, 0, 0]], dtype=torch.float64))


@pytest.mark.slow
def test_detour_reaches_a_goal_behind_a_wall(arm, q_home):
    """A thin wall across the middle of a straight hand line: tracking the line stalls in front
    of it (the collision term holds the arm back, 0.31 m from the goal); a detour around the
    wall reaches the goal collision-free."""
    q_goal = q_home + torch.tensor([0.5, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0, 0.0], dtype=torch.float64)
    start, goal = arm.link_pose(q_home)[:3, 3], arm.link_pose(q_goal)[:3, 3]
    T_wb = torch.linalg.inv(base_from_world(arm))
    middle = T_wb[:3, :3] @ ((start + goal) / 2) + T_wb[:3, 3]
    direction = T_wb[:3, :3] @ (goal - start)
    axis = int(direction.abs().argmax())  # the wall is thin along the world axis of the motion
    size = [0.16, 0.16, 0.16]
    size[axis] = 0.02
    wall = ObstacleProvider(arm, obstacles=[{"type": "box", "center": middle.tolist(), "size": size}])
    s = torch.linspace(0, 1, 151, dtype=torch.float64)[:, None]
    targets = (1 - s) * start + s * goal
    w = CollisionIKWeights(detour_clearance=0.08, speed_limit=2.0)
    direct = plan_collision_ik(arm, q_home, targets, (wall,), w, dt=0.01, detours=False)
    assert direct.goal_error_m > 0.2 and direct.min_distance_m >= 0.0  # stalled in front of the wall
    planned = plan_collision_ik(arm, q_home, targets, (wall,), w, dt=0.01)
    assert planned.reached(w.goal_tolerance) and planned.route and planned.attempts >= 2
    assert float(wall.signed_distances(planned.q).min()) >= 0.0
