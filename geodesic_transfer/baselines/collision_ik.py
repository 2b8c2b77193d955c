"""CollisionIK-style baseline (after Rakita et al., ICRA 2021), in torch.

Per waypoint t of an interpolated hand path x*(t), solve a weighted-sum IK from the previous
solution:

    min_q  w_ee |x(q) - x*_t|^2                               end-effector matching
         + w_v |q - q_{t-1}|^2 + w_a |q - 2 q_{t-1} + q_{t-2}|^2
         + w_j |q - 3 q_{t-1} + 3 q_{t-2} - q_{t-3}|^2         smoothness (vel, acc, jerk)
         + w_c sum_r relu(m - d_r(q))^2 / m^2                   self + environment collision
         + w_l sum_i relu(m_l - margin_i(q))^2 / m_l^2          joint limits
    (then clamp q to the joint limits).

The original uses groove losses and a neural collision estimate; the weighted-sum structure,
terms and sequential warm-started solve are kept. Like the original it is greedy per
waypoint and can get stuck in front of obstacles (local minima), which the paper notes.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class CollisionIKWeights:
    end_effector: float = 50.0
    velocity: float = 0.5
    acceleration: float = 0.2
    jerk: float = 0.1
    collision: float = 5.0
    joint_limits: float = 5.0
    collision_margin: float = 0.05  # m
    limit_margin: float = 0.05  # rad
    iterations: int = 8


def solve_collision_ik(
    arm, q_start: torch.Tensor, hand_targets: torch.Tensor, providers=(), weights: CollisionIKWeights | None = None
) -> torch.Tensor:
    """Joint trajectory (T, d) tracking ``hand_targets`` (T, 3) (base frame) from ``q_start``."""
    w = weights or CollisionIKWeights()
    q_prev = [q_start.to(torch.float64).clone()] * 3
    out = []
    for target in hand_targets:
        q_new = _solve_waypoint(arm, target, q_prev, providers, w)
        out.append(q_new)
        q_prev = [q_prev[-2], q_prev[-1], q_new]
    return torch.stack(out)


def _solve_waypoint(arm, target, q_prev, providers, w: CollisionIKWeights) -> torch.Tensor:
    """One weighted-sum IK solve from the previous waypoint, clamped to the joint limits."""
    q = q_prev[-1].clone().requires_grad_(True)
    optimizer = torch.optim.LBFGS([q], lr=1.0, max_iter=w.iterations, line_search_fn="strong_wolfe")
    p1, p2, p3 = q_prev[-1], q_prev[-2], q_prev[-3]
    lower, upper = arm.lower, arm.upper

    def closure():
        optimizer.zero_grad()
        x = arm.link_pose(q[None])[0, :3, 3]
        cost = w.end_effector * (x - target).pow(2).sum()
        cost = cost + w.velocity * (q - p1).pow(2).sum()
        cost = cost + w.acceleration * (q - 2 * p1 + p2).pow(2).sum()
        cost = cost + w.jerk * (q - 3 * p1 + 3 * p2 - p3).pow(2).sum()
        for provider in providers:
            if provider is None or not provider.num_regions:
                continue
            d = provider.distances(q[None]).distance[0]
            cost = cost + w.collision * (torch.relu(w.collision_margin - d) / w.collision_margin).pow(2).sum()
        margin = torch.minimum(q - lower, upper - q)
        cost = cost + w.joint_limits * (torch.relu(w.limit_margin - margin) / w.limit_margin).pow(2).sum()
        cost.backward()
        return cost

    optimizer.step(closure)
    with torch.no_grad():
        return torch.minimum(torch.maximum(q.detach(), lower), upper)
