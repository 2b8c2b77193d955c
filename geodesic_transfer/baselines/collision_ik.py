"""CollisionIK-style baseline (after Rakita et al., ICRA 2021), in torch.

Per waypoint t of an interpolated hand path x*(t), solve a weighted-sum IK from the previous
solution:

    min_q  w_ee |x(q) - x*_t|^2                               end-effector matching
         + w_v |q - q_{t-1}|^2 + w_a |q - 2 q_{t-1} + q_{t-2}|^2
         + w_j |q - 3 q_{t-1} + 3 q_{t-2} - q_{t-3}|^2         smoothness (vel, acc, jerk)
         + w_c sum_r relu(m - d_r(q))^2 / m^2                   self + environment collision
         + w_l sum_i relu(m_l - margin_i(q))^2 / m_l^2          joint limits
    (then clamp q to the joint limits).

Every term is a squared residual, so each waypoint is solved by damped Gauss-Newton
(Levenberg-Marquardt) with exact residual Jacobians: the hand Jacobian, the identity for
the smoothness terms, grad d_r = -J_r^T n_r for the collision terms of the regions within
the margin (:func:`~geodesic_transfer.metrics.task_space.distance_gradients`) and
+-1 for the joint limits. No autograd graph is built, which makes a waypoint a few
forward passes.

The original uses groove losses, a neural collision estimate and its own optimiser; the
weighted-sum structure, terms and sequential warm-started solve are kept. Like the original
it is greedy per waypoint and can get stuck in front of obstacles (local minima), which the
paper notes.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from geodesic_transfer.metrics.task_space import distance_gradients, provider_witnesses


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
    iterations: int = 8  # Levenberg-Marquardt steps per waypoint (at most)
    step_tolerance: float = 3e-4  # rad: stop when a step is smaller (0.3 mm at 1 m)


def solve_collision_ik(
    arm, q_start: torch.Tensor, hand_targets: torch.Tensor, providers=(), weights: CollisionIKWeights | None = None
) -> torch.Tensor:
    """Joint trajectory (T, d) tracking ``hand_targets`` (T, 3) (base frame) from ``q_start``:
    row 0 is ``q_start`` itself (where the robot is at the first waypoint; solving waypoint 0
    too could move it, e.g. out of the collision margin, and the trajectory would then jump
    at t = 0), rows t >= 1 the waypoint solves."""
    w = weights or CollisionIKWeights()
    problem = _WaypointProblem(arm, [p for p in providers if p is not None and p.num_regions], w)
    q_prev = [q_start.to(torch.float64).detach().clone()] * 3
    out = [q_prev[-1].clone()]
    with torch.no_grad():
        for target in hand_targets[1:].to(torch.float64):
            q_new = problem.solve(target, q_prev)
            out.append(q_new)
            q_prev = [q_prev[-2], q_prev[-1], q_new]
    return torch.stack(out)


class _WaypointProblem:
    """Residuals r(q) and their Jacobian of one waypoint's weighted sum, and its LM solve."""

    def __init__(self, arm, providers, w: CollisionIKWeights):
        self.arm, self.providers, self.w = arm, providers, w
        self.end_link = torch.tensor([arm.link_index(arm.end_link)])
        self.origin = torch.zeros(1, 3, dtype=torch.float64)
        self.eye = torch.eye(arm.dof, dtype=torch.float64)
        # (q, geometry): a waypoint starts where the previous one ended
        self._cached: tuple[torch.Tensor, tuple] | None = None

    def geometry(self, q: torch.Tensor):
        """Hand position and Jacobian, and per provider the distances d_r within the margin
        with their gradients grad d_r = -J_r^T n_r, at q (d,)."""
        if self._cached is not None and torch.equal(self._cached[0], q):
            return self._cached[1]
        arm, margin = self.arm, self.w.collision_margin
        q2 = q[None]
        frames = arm.joint_frames(q2)  # one forward-kinematics pass for the hand and all distances
        x, J_hand = arm.point_jacobians(q2, self.end_link, self.origin, frames)
        near = []
        for provider in self.providers:
            result = provider_witnesses(provider, q2, frames)
            active = torch.nonzero(result.distance[0] < margin).flatten()
            if len(active) == 0:
                continue
            result = result.select(active)
            near.append((result.distance[0], distance_gradients(arm, q2, frames, result)[0]))
        geometry = (x[0, 0], J_hand[0, 0], near)
        self._cached = (q.clone(), geometry)
        return geometry

    def residuals(self, q: torch.Tensor, target, q_prev):
        """(r (n,), J (n, d)); cost = |r|^2 is the objective of the module docstring."""
        w, arm = self.w, self.arm
        p1, p2, p3 = q_prev[-1], q_prev[-2], q_prev[-3]
        x, J_hand, near = self.geometry(q)
        s = w.end_effector**0.5
        parts, jacs = [s * (x - target)], [s * J_hand]
        for weight, value in (
            (w.velocity, q - p1),
            (w.acceleration, q - 2 * p1 + p2),
            (w.jerk, q - 3 * p1 + 3 * p2 - p3),
        ):
            parts.append(weight**0.5 * value)
            jacs.append(weight**0.5 * self.eye)
        s = w.collision**0.5 / w.collision_margin
        for d, grad in near:  # r = s (m - d) for d < m
            parts.append(s * (w.collision_margin - d))
            jacs.append(-s * grad)
        lower_side = (q - arm.lower) <= (arm.upper - q)
        margin = torch.where(lower_side, q - arm.lower, arm.upper - q)
        s = w.joint_limits**0.5 / w.limit_margin
        near_limit = margin < w.limit_margin
        parts.append(s * torch.relu(w.limit_margin - margin))
        # d margin / dq_i = +1 on the lower side, -1 on the upper side
        jacs.append(torch.diag(torch.where(near_limit, -s * torch.where(lower_side, 1.0, -1.0), 0.0).to(q)))
        return torch.cat(parts), torch.cat(jacs, 0)

    def solve(self, target, q_prev) -> torch.Tensor:
        """Levenberg-Marquardt from the previous waypoint, then clamped to the joint limits."""
        q = q_prev[-1].clone()
        r, J = self.residuals(q, target, q_prev)
        cost = float(r @ r)
        damping = 1e-3
        for _ in range(self.w.iterations):
            g = J.T @ r
            H = J.T @ J
            while True:
                step = -torch.linalg.solve(H + damping * torch.diag(H.diagonal().clamp(min=1e-9)), g)
                if float(step.abs().max()) < self.w.step_tolerance:
                    break  # converged: the next step would be negligible
                r_new, J_new = self.residuals(q + step, target, q_prev)
                cost_new = float(r_new @ r_new)
                if cost_new < cost or damping > 1e8:
                    break
                damping *= 10.0
            if float(step.abs().max()) < self.w.step_tolerance or cost_new >= cost:
                break  # converged, or no descent step left
            q, r, J, cost = q + step, r_new, J_new, cost_new
            damping = max(damping / 10.0, 1e-9)
        return torch.minimum(torch.maximum(q, self.arm.lower), self.arm.upper)
