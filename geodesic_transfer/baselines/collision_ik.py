"""CollisionIK-style baseline (after Rakita et al., RSS 2021, and RelaxedIK), in torch.

Per waypoint t of a hand path (positions x*_t and, where given, orientations R*_t), solve a
weighted sum from the previous solutions:

    min_q  w_p g(|x(q) - x*_t|) + w_o g(|log(R*_t R(q)^T)|)          end-effector pose goal
         + w_v g(|q - q_{t-1}|) + w_a g(|q - 2 q_{t-1} + q_{t-2}|)
         + w_j g(|q - 3 q_{t-1} + 3 q_{t-2} - q_{t-3}|)               velocity, acceleration, jerk
         + w_c sum_r relu(m - d_r(q))^2 / m^2                          self + environment collision
         + w_l sum_i relu(m_l - margin_i(q))^2 / m_l^2                 joint limits
    (then clamp each joint's step from q_{t-1} to ``speed_limit`` x its velocity limit x dt, as
    the original bounds its steps by the velocity limits, and q to the joint limits),

with RelaxedIK's groove loss g(x) = 1 - exp(-x^2 / (2 c^2)) + f x^2 (its
``-exp(-x^2/(2c^2)) + f x^2`` shifted by 1 to be >= 0: the same minimiser): a narrow Gaussian
groove that pulls hard near the goal on a wide quadratic. The collision distances d_r are
those of our capsule model (the original learns a neural estimate of them).

Every term is a squared norm of a residual vector: the groove of a vector e is
|k(|e|) e|^2 with k(s) = sqrt(g(s) / s^2), smooth at 0. So each waypoint is solved by damped
Gauss-Newton (Levenberg-Marquardt) with exact residual Jacobians: the hand's positional and
angular Jacobians (the rotation error's through the inverse right Jacobian of SO(3)), the
identity for the smoothness terms, grad d_r = -J_r^T n_r for the collision terms of the regions
within the margin (:func:`~geodesic_transfer.metrics.task_space.distance_gradients`) and +-1
for the joint limits. No autograd graph is built, which makes a waypoint a few forward passes.

A greedy per-waypoint solve follows its targets into local minima (the hand under a table whose
straight path to the goal runs through it). :func:`plan_collision_ik` therefore tracks the
given hand path where it is the human's (goal interpolation along that path), and otherwise
tries, after the straight path, a sequence of intermediate targets: detours that leave the
obstacles' bounding boxes sideways (by ``detour_clearance``), pass them and come back, shortest
first, until one reaches the goal (within ``goal_tolerance``) without a collision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch

from geodesic_transfer.collision.obstacles import base_from_world
from geodesic_transfer.metrics.task_space import distance_gradients, provider_witnesses
from geodesic_transfer.retarget.ik import rotation_error


@dataclass(frozen=True)
class CollisionIKWeights:
    """Weights and settings of the weighted sum (module docstring); an experiment config sets
    them per scene (a ``collision_ik`` variant's ``weights``)."""

    position: float = 1.0  # w_p (groove of the hand position error, m)
    orientation: float = 0.05  # w_o (groove of the hand rotation error, rad); 0: position only
    velocity: float = 0.01  # w_v
    acceleration: float = 0.004  # w_a
    jerk: float = 0.002  # w_j
    collision: float = 5.0  # w_c
    joint_limits: float = 5.0  # w_l
    groove_width: float = 0.1  # c of the groove loss (m, rad)
    groove_quadratic: float = 10.0  # f of the groove loss
    collision_margin: float = 0.05  # m
    limit_margin: float = 0.05  # rad
    iterations: int = 8  # Levenberg-Marquardt steps per waypoint (at most)
    step_tolerance: float = 3e-4  # rad: stop when a step is smaller (0.3 mm at 1 m)
    speed_limit: float = 20.0  # a waypoint moves each joint by at most this x its velocity limit x dt
    goal_tolerance: float = 0.01  # m: a solve ending farther from the last target has not reached it
    detour_clearance: float = 0.15  # m: intermediate targets clear an obstacle's bounding box by this

    def validate_values(self) -> list[tuple[str, str]]:
        """(field, problem) for each value out of its range (empty: all valid)."""
        out = []
        for name in ("position", "orientation", "velocity", "acceleration", "jerk", "collision", "joint_limits"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                out.append((name, f"must be a finite weight >= 0, got {value}."))
        for name in (
            "groove_width",
            "groove_quadratic",
            "collision_margin",
            "limit_margin",
            "step_tolerance",
            "speed_limit",
            "goal_tolerance",
            "detour_clearance",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                out.append((name, f"must be a finite number > 0, got {value}."))
        if self.iterations < 1:
            out.append(("iterations", f"must be an integer >= 1, got {self.iterations}."))
        if self.position <= 0:
            out.append(("position", "must be > 0: without the position goal nothing is tracked."))
        return out


@dataclass
class CollisionIKResult:
    """A CollisionIK trajectory ``q`` (T, d) and how it was found: ``route`` the intermediate
    hand targets (base frame) of the detour taken (empty: the given path), ``goal_error_m`` the
    hand's distance from the last target at the end, ``min_distance_m`` the smallest signed
    distance of any region over the trajectory (inf without regions), ``attempts`` the hand
    paths tracked."""

    q: torch.Tensor
    route: list[list[float]] = field(default_factory=list)
    goal_error_m: float = math.inf
    min_distance_m: float = math.inf
    attempts: int = 1

    def reached(self, tolerance: float) -> bool:
        return self.goal_error_m <= tolerance and self.min_distance_m >= 0.0


def solve_collision_ik(
    arm,
    q_start: torch.Tensor,
    hand_targets: torch.Tensor,
    providers=(),
    weights: CollisionIKWeights | None = None,
    *,
    orientation_targets: torch.Tensor | None = None,
    dt: float | None = None,
) -> torch.Tensor:
    """Joint trajectory (T, d) tracking ``hand_targets`` (T, 3) (base frame, and
    ``orientation_targets`` (T, 3, 3) where given) from ``q_start``, greedily: row 0 is
    ``q_start`` itself (where the robot is at the first waypoint; solving waypoint 0 too could
    move it, e.g. out of the collision margin, and the trajectory would then jump at t = 0),
    rows t >= 1 the waypoint solves, ``dt`` s apart (None: steps unbounded)."""
    q, _ = _track(
        arm, q_start, hand_targets, _active(providers), weights or CollisionIKWeights(), orientation_targets, dt
    )
    assert q is not None  # only a tracking that stops on a collision returns none
    return q


def _track(
    arm, q_start, hand_targets, providers, w: CollisionIKWeights, orientation_targets, dt, stop_on_collision=False
):
    """(q (T, d), the smallest signed distance of any region at the waypoints) of the greedy
    tracking; q is None where ``stop_on_collision`` ended it at a waypoint in collision."""
    problem = _WaypointProblem(arm, providers, w)
    max_step = None if dt is None else w.speed_limit * arm.velocity_limits.to(torch.float64) * dt
    use_rotation = orientation_targets is not None and w.orientation > 0
    q_prev = [q_start.to(torch.float64).detach().clone()] * 3
    out = [q_prev[-1].clone()]
    smallest = math.inf
    with torch.no_grad():
        for t in range(1, len(hand_targets)):
            R = orientation_targets[t].to(torch.float64) if use_rotation else None
            q_new = problem.solve(hand_targets[t].to(torch.float64), q_prev, R)
            if max_step is not None:
                q_new = q_prev[-1] + torch.maximum(torch.minimum(q_new - q_prev[-1], max_step), -max_step)
            out.append(q_new)
            q_prev = [q_prev[-2], q_prev[-1], q_new]
            if providers:  # the next waypoint starts here: its geometry is reused
                smallest = min(smallest, problem.geometry(q_new)[5])
                if stop_on_collision and smallest < 0.0:
                    return None, smallest
    return torch.stack(out), smallest


def plan_collision_ik(
    arm,
    q_start: torch.Tensor,
    hand_targets: torch.Tensor,
    providers=(),
    weights: CollisionIKWeights | None = None,
    *,
    orientation_targets: torch.Tensor | None = None,
    dt: float | None = None,
    detours: bool = True,
) -> CollisionIKResult:
    """:func:`solve_collision_ik` along ``hand_targets``; where that does not reach the last
    target collision-free and ``detours`` is set (no human hand path to follow), the detour
    routes around the obstacles (module docstring), shortest first, until one does (a detour is
    given up at its first waypoint in collision). Returns the first that reaches the goal, else
    the attempt ending closest to it without a collision (else the given path's)."""
    w = weights or CollisionIKWeights()
    active = _active(providers)
    targets = hand_targets.to(torch.float64)

    def attempt(path: torch.Tensor, route: list[list[float]], stop: bool) -> CollisionIKResult:
        q, smallest = _track(arm, q_start, path, active, w, orientation_targets, dt, stop_on_collision=stop)
        if q is None:
            return CollisionIKResult(q_start[None], route, math.inf, smallest)
        with torch.no_grad():
            end = arm.link_pose(q[-1])[:3, 3]
        return CollisionIKResult(q, route, float((end - targets[-1]).norm()), smallest)

    direct = attempt(targets, [], False)
    if direct.reached(w.goal_tolerance) or not detours:
        return direct
    tried = [direct]
    for route in _detour_routes(arm, targets, active, w.detour_clearance):
        result = attempt(_along(route, targets), route.tolist(), True)
        tried.append(result)
        if result.reached(w.goal_tolerance):
            break
    free = [r for r in tried if r.min_distance_m >= 0.0]
    best = next((r for r in tried if r.reached(w.goal_tolerance)), None)
    best = best or (min(free, key=lambda r: r.goal_error_m) if free else direct)
    best.attempts = len(tried)
    return best


def orientations_between(rotations: torch.Tensor, times: torch.Tensor, at: torch.Tensor) -> torch.Tensor:
    """Hand orientations (T, 3, 3) at times ``at`` (T,) between the key orientations
    ``rotations`` (K, 3, 3) at ``times`` (K,): geodesic interpolation on SO(3) (slerp),
    held before the first and after the last key."""
    rotations, times, at = rotations.to(torch.float64), times.to(torch.float64), at.to(torch.float64)
    if len(times) == 1:
        return rotations[:1].expand(len(at), 3, 3).clone()
    k = torch.searchsorted(times, at, right=True).clamp(1, len(times) - 1) - 1
    span = (times[k + 1] - times[k]).clamp(min=1e-12)
    s = ((at - times[k]) / span).clamp(0.0, 1.0)
    R0, R1 = rotations[k], rotations[k + 1]
    step = rotation_error(R1, R0)  # log(R1 R0^T) (T, 3)
    return _exp_so3(s[:, None] * step) @ R0


def _active(providers) -> list:
    return [p for p in providers if p is not None and p.num_regions]


def _exp_so3(v: torch.Tensor) -> torch.Tensor:
    """Rodrigues: exp([v]x) (..., 3, 3) of rotation vectors v (..., 3)."""
    angle = v.norm(dim=-1, keepdim=True)[..., None]
    K = _skew(v)
    small = angle < 1e-8
    a = torch.where(small, torch.ones_like(angle), torch.sin(angle) / angle.clamp(min=1e-12))
    b = torch.where(small, torch.full_like(angle, 0.5), (1 - torch.cos(angle)) / angle.clamp(min=1e-12) ** 2)
    eye = torch.eye(3, dtype=v.dtype, device=v.device)
    return eye + a * K + b * (K @ K)


def _skew(v: torch.Tensor) -> torch.Tensor:
    zero = torch.zeros_like(v[..., 0])
    return torch.stack(
        [
            torch.stack([zero, -v[..., 2], v[..., 1]], -1),
            torch.stack([v[..., 2], zero, -v[..., 0]], -1),
            torch.stack([-v[..., 1], v[..., 0], zero], -1),
        ],
        -2,
    )


def _inverse_right_jacobian(phi: torch.Tensor) -> torch.Tensor:
    """J_r^-1(phi) (3, 3) of SO(3): log(exp(phi) exp(delta)) = phi + J_r^-1(phi) delta + O(delta^2)."""
    theta = float(phi.norm())
    K = _skew(phi)
    if theta < 1e-6:
        coefficient = 1.0 / 12.0
    else:
        coefficient = 1.0 / theta**2 - (1.0 + math.cos(theta)) / (2.0 * theta * math.sin(theta))
    return torch.eye(3, dtype=phi.dtype) + 0.5 * K + coefficient * (K @ K)


def _groove(e: torch.Tensor, c: float, f: float) -> tuple[torch.Tensor, torch.Tensor]:
    """(k e, d(k e)/de) of a residual vector e: |k e|^2 = g(|e|) = 1 - exp(-|e|^2/(2c^2)) + f |e|^2."""
    s2 = float(e @ e)
    u = s2 / (2 * c * c)
    if u < 1e-6:
        phi, dphi = 1.0 - u / 2.0, -0.5 + u / 3.0
    else:
        phi = -math.expm1(-u) / u
        dphi = (math.exp(-u) * (1.0 + u) - 1.0) / (u * u)
    k = math.sqrt(phi / (2 * c * c) + f)
    dk_over_s = dphi / (2 * c * c) / (c * c) / (2 * k)  # (dk/ds) / s
    eye = torch.eye(len(e), dtype=e.dtype)
    return k * e, k * eye + dk_over_s * torch.outer(e, e)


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
        """Hand position, rotation, positional and angular Jacobians, per provider the
        distances d_r within the margin with their gradients grad d_r = -J_r^T n_r, and the
        smallest distance of all regions, at q (d,)."""
        if self._cached is not None and torch.equal(self._cached[0], q):
            return self._cached[1]
        arm, margin = self.arm, self.w.collision_margin
        q2 = q[None]
        frames = arm.joint_frames(q2)  # one forward-kinematics pass for the hand and all distances
        x, J_hand = arm.point_jacobians(q2, self.end_link, self.origin, frames)
        R = arm.link_transforms(q2, frames)[0, int(self.end_link[0]), :3, :3]
        anchor = int(arm.link_anchor[int(self.end_link[0])])
        revolute = torch.tensor(arm._revolute, dtype=torch.float64)
        mask = (torch.arange(arm.dof) <= anchor).to(torch.float64)
        J_angular = (frames.axis[0] * (revolute * mask)[:, None]).T  # (3, d)
        near, smallest = [], math.inf
        for provider in self.providers:
            result = provider_witnesses(provider, q2, frames)
            smallest = min(smallest, float(result.distance[0].min()))
            active = torch.nonzero(result.distance[0] < margin).flatten()
            if len(active) == 0:
                continue
            result = result.select(active)
            near.append((result.distance[0], distance_gradients(arm, q2, frames, result)[0]))
        geometry = (x[0, 0], J_hand[0, 0], R, J_angular, near, smallest)
        self._cached = (q.clone(), geometry)
        return geometry

    def residuals(self, q: torch.Tensor, target, q_prev, R_target=None):
        """(r (n,), J (n, d)); cost = |r|^2 is the objective of the module docstring."""
        w, arm = self.w, self.arm
        c, f = w.groove_width, w.groove_quadratic
        p1, p2, p3 = q_prev[-1], q_prev[-2], q_prev[-3]
        x, J_hand, R, J_angular, near, _ = self.geometry(q)
        parts, jacs = [], []

        def groove(weight: float, e: torch.Tensor, de: torch.Tensor) -> None:
            value, d_value = _groove(e, c, f)
            parts.append(weight**0.5 * value)
            jacs.append(weight**0.5 * d_value @ de)

        groove(w.position, x - target, J_hand)
        if R_target is not None:
            e = rotation_error(R_target, R)  # log(R* R^T); d e = -J_r^-1(e) J_angular dq
            groove(w.orientation, e, -_inverse_right_jacobian(e) @ J_angular)
        for weight, value in (
            (w.velocity, q - p1),
            (w.acceleration, q - 2 * p1 + p2),
            (w.jerk, q - 3 * p1 + 3 * p2 - p3),
        ):
            groove(weight, value, self.eye)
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

    def solve(self, target, q_prev, R_target=None) -> torch.Tensor:
        """Levenberg-Marquardt from the previous waypoint, then clamped to the joint limits."""
        q = q_prev[-1].clone()
        r, J = self.residuals(q, target, q_prev, R_target)
        cost = float(r @ r)
        damping = 1e-3
        for _ in range(self.w.iterations):
            g = J.T @ r
            H = J.T @ J
            while True:
                step = -torch.linalg.solve(H + damping * torch.diag(H.diagonal().clamp(min=1e-9)), g)
                if float(step.abs().max()) < self.w.step_tolerance:
                    break  # converged: the next step would be negligible
                r_new, J_new = self.residuals(q + step, target, q_prev, R_target)
                cost_new = float(r_new @ r_new)
                if cost_new < cost or damping > 1e8:
                    break
                damping *= 10.0
            if float(step.abs().max()) < self.w.step_tolerance or cost_new >= cost:
                break  # converged, or no descent step left
            q, r, J, cost = q + step, r_new, J_new, cost_new
            damping = max(damping / 10.0, 1e-9)
        return torch.minimum(torch.maximum(q, self.arm.lower), self.arm.upper)


def _bounding_boxes(arm, providers) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """(lower, upper) (3,) base-frame bounding box of every obstacle of the obstacle providers."""
    boxes = []
    T = base_from_world(arm)
    for provider in providers:
        for obstacle in getattr(provider, "obstacles", ()):
            prim = obstacle.primitive(T)
            if obstacle.kind == "box":
                extent = prim.rotation.abs() @ prim.half_size
                boxes.append((prim.center - extent, prim.center + extent))
            elif obstacle.kind == "sphere":
                boxes.append((prim.center - prim.radius, prim.center + prim.radius))
            else:  # capsule
                lo, hi = torch.minimum(prim.a, prim.b), torch.maximum(prim.a, prim.b)
                boxes.append((lo - prim.radius, hi + prim.radius))
    return boxes


def _crosses(path: torch.Tensor, lower: torch.Tensor, upper: torch.Tensor) -> bool:
    return bool(((path >= lower) & (path <= upper)).all(-1).any())


def _detour_routes(arm, targets: torch.Tensor, providers, clearance: float) -> list[torch.Tensor]:
    """Intermediate-target routes (P, 3) from the first target to the last, shortest first:
    for every obstacle whose bounding box (grown by ``clearance``) the hand path enters, and
    every axis direction of the base frame, start -> start moved out of the grown box along
    the direction -> the goal moved out alike -> goal; routes whose hand path still enters the
    box grown by half the clearance are left out."""
    start, goal = targets[0], targets[-1]
    routes = []
    for lower, upper in _bounding_boxes(arm, providers):
        lower, upper = lower - clearance, upper + clearance
        if not _crosses(targets, lower, upper):
            continue
        for axis in range(3):
            for bound in (lower[axis], upper[axis]):
                points = [start]
                for end in (start, goal):
                    moved = end.clone()
                    outside = end[axis] <= bound if bound == lower[axis] else end[axis] >= bound
                    if not outside:
                        moved[axis] = bound
                    points.append(moved)
                points.append(goal)
                route = torch.stack(points)
                keep = torch.cat([torch.tensor([True]), (route[1:] - route[:-1]).norm(dim=-1) > 1e-9])
                route = route[keep]
                if not _crosses(_along(route, targets), lower + clearance / 2, upper - clearance / 2):
                    routes.append(route)  # a route through the box itself is no detour
    return sorted(routes, key=lambda r: float((r[1:] - r[:-1]).norm(dim=-1).sum()))


def _along(route: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Hand targets (T, 3) on the polyline ``route`` with the progress of ``targets`` (T, 3):
    each target's fraction of the path length travelled becomes that fraction of the route's."""
    steps = (targets[1:] - targets[:-1]).norm(dim=-1)
    total = float(steps.sum())
    n = len(targets)
    if total > 0:
        progress = torch.cat([torch.zeros(1, dtype=torch.float64), steps.cumsum(0)]) / total
    else:
        progress = torch.linspace(0.0, 1.0, n, dtype=torch.float64)
    legs = (route[1:] - route[:-1]).norm(dim=-1)
    cumulative = torch.cat([torch.zeros(1, dtype=torch.float64), legs.cumsum(0)])
    along = progress * cumulative[-1]
    k = torch.searchsorted(cumulative, along, right=True).clamp(1, len(route) - 1) - 1
    s = ((along - cumulative[k]) / legs[k].clamp(min=1e-12)).clamp(0.0, 1.0)
    return route[k] + s[:, None] * (route[k + 1] - route[k])
