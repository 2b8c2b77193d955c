"""Restoration (phase 1 of the solver): move infeasible initial paths out of the strict regions.

A rank-one barrier metric only penalises velocity TOWARDS a region, so a path lying inside
a region and moving along it would cost little under the barrier energy. Restoration
minimises instead, over the control points c of the not-a-knot spline zeta(t; c),

    P(c) = sum_k sum_r relu(m - d_r(zeta(t_k)))^2 + 1e-4 sum_k |zeta'(t_k)|^2 / (2N + 1)

on the 2N + 1 guard samples t_k = k / 2N (m = ``restoration_margin``, d_r the exact
distances of the strict regions; the small Euclidean curve energy keeps the spline smooth),
in chunks of 10 L-BFGS iterations until the dense check of every problem clears the regions
by m / 2. P is zero once every sample has the margin.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import cast

import torch

from geodesic_transfer.geodesics.constraints import Constraints
from geodesic_transfer.geodesics.lbfgs import minimise, restrict
from geodesic_transfer.geodesics.settings import SolverSettings
from geodesic_transfer.geodesics.spline import CubicSpline, spline_basis
from geodesic_transfer.robot.kinematics_cache import shared_kinematics


def restoration_penalty(
    strict: Constraints,
    q_start: torch.Tensor,
    q_goal: torch.Tensor,
    num_control_points: int,
    num_samples: int,
    margin: float,
) -> Callable[[torch.Tensor, torch.Tensor], tuple[torch.Tensor, Callable[[], torch.Tensor], None]]:
    """P (module docstring) as an objective of :func:`~geodesic_transfer.geodesics.lbfgs.minimise`:
    ``penalty(c (n, K d), idx (n,)) -> (P (n,), gradient, None)`` for problems q_start, q_goal (B, d)."""
    K, d, dev = num_control_points, q_start.shape[-1], q_start.device
    times = torch.linspace(0.0, 1.0, 2 * num_samples + 1, dtype=torch.float64, device=dev)
    A0, A1, _ = spline_basis(K, times, device=dev)

    def penalty(c: torch.Tensor, idx: torch.Tensor) -> tuple[torch.Tensor, Callable[[], torch.Tensor], None]:
        n = len(idx)

        def spline(c_: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            knots = torch.cat([q_start[idx, None], c_.reshape(n, K, d), q_goal[idx, None]], 1)
            smooth = 1e-4 * (A1 @ knots).pow(2).sum((-1, -2)) / len(times)
            return (A0 @ knots).reshape(-1, d), smooth

        with torch.no_grad(), shared_kinematics():
            q, smooth = spline(c)
            depth = [torch.relu(margin - check.distances(q)) for check in strict.checks]
            P = cast(torch.Tensor, sum(v.pow(2).sum(-1) for v in depth)).reshape(n, -1).sum(-1) + smooth

        def gradient() -> torch.Tensor:
            """Through the samples with a region within the margin only (the others
            contribute nothing), for accepted steps only."""
            c_ = c.detach().requires_grad_(True)
            with torch.enable_grad():
                q_, smooth_ = spline(c_)
                total = smooth_.sum()
                for check, v in zip(strict.checks, depth, strict=True):
                    rows = torch.nonzero((v > 0).any(-1)).flatten()
                    if len(rows):
                        total = total + torch.relu(margin - check.distances(q_[rows])).pow(2).sum()
                return torch.autograd.grad(total, c_)[0]

        return P, gradient, None

    return penalty


def strict_clearance(
    strict: Constraints, q_start: torch.Tensor, q_goal: torch.Tensor, x: torch.Tensor, dense_samples: int
) -> torch.Tensor:
    """Smallest distance to a strict region (B,) (+inf without) of the splines with control
    points x (B, K d) between q_start and q_goal (B, d), on ``dense_samples`` + 1 equally
    spaced samples."""
    B, d = q_start.shape
    t = torch.linspace(0.0, 1.0, dense_samples + 1, dtype=torch.float64, device=q_start.device)
    with torch.no_grad():
        dense_q = CubicSpline(q_start, q_goal, x.reshape(B, -1, d)).positions(t).reshape(-1, d)
        return strict.clearance(dense_q).reshape(B, -1).min(-1).values


def restore(
    strict: Constraints,
    q_start: torch.Tensor,
    q_goal: torch.Tensor,
    x: torch.Tensor,
    which: torch.Tensor,
    num_samples: int,
    settings: SolverSettings,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Restore the problems ``which`` (B,) bool of control points x (B, K d), in chunks of 10
    iterations, stopping as soon as every one clears by half the margin. Returns the control
    points (B, K d) and the dense strict clearance of every problem (B,)."""
    x = x.clone()
    dense = settings.dense_factor * num_samples
    penalty = restoration_penalty(
        strict, q_start, q_goal, settings.num_control_points, num_samples, settings.restoration_margin
    )
    chunk = replace(settings, max_iterations=10)
    clear = None
    for _ in range(max(1, settings.max_iterations // 10)):
        sub = torch.nonzero(which).flatten()
        if len(sub) == 0:
            break
        run = minimise(restrict(penalty, sub), x[sub], chunk)
        x[sub] = run.x
        clear = strict_clearance(strict, q_start, q_goal, x, dense)
        which = which & (clear <= settings.restoration_margin / 2)
    return x, (strict_clearance(strict, q_start, q_goal, x, dense) if clear is None else clear)
