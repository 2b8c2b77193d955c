"""Initial-value geodesics: integrate qdd = -Gamma(q)[qd, qd] from (q0, qd0).

State y = (q, qd); fixed-step classic RK4, or adaptive Dormand-Prince 5(4) with a per-step
error control over the whole batch. Used to validate spline geodesics (paper Fig. 5a:
shooting from a spline's start with its initial velocity retraces it) and for figures.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import torch

from geodesic_transfer.errors import SolverError
from geodesic_transfer.geodesics.constraints import constraints_from_metric
from geodesic_transfer.metrics.base import Metric


@dataclass(frozen=True)
class GeodesicTrajectory:
    """Times (T,), positions and velocities (B, T, d) of integrated geodesics."""

    times: torch.Tensor
    positions: torch.Tensor
    velocities: torch.Tensor
    steps: int
    rejected_steps: int = 0


def _check(metric: Metric, q0: torch.Tensor, qd0: torch.Tensor, duration: float):
    """(B, d) float64 copies of q0, qd0, detached: the integrators return values only (the
    geodesic acceleration they step with carries no gradient, so autograd through them
    would silently miss its dependence on q and qd)."""
    q0 = torch.as_tensor(q0, dtype=torch.float64).detach()
    qd0 = torch.as_tensor(qd0, dtype=torch.float64).detach()
    q0 = q0[None] if q0.dim() == 1 else q0
    qd0 = qd0[None] if qd0.dim() == 1 else qd0
    if q0.dim() != 2 or q0.shape != qd0.shape or q0.shape[-1] != metric.dof or len(q0) == 0:
        raise SolverError(f"q0 {tuple(q0.shape)} and qd0 {tuple(qd0.shape)} must both be (B, {metric.dof}), B >= 1.")
    if not (bool(torch.isfinite(q0).all()) and bool(torch.isfinite(qd0).all())):
        raise SolverError("q0 or qd0 contains NaN or inf; pass finite values.")
    if isinstance(duration, bool) or not isinstance(duration, numbers.Real) or not 0 < duration < math.inf:
        raise SolverError(f"duration must be a finite number > 0 (s), got {duration!r}.")
    # inside a strict region the barrier is the solvers' finite extension, not a metric
    inside = constraints_from_metric(metric, strict_only=True).first_inside(q0)
    if inside is not None:
        kind, bad, distance = inside
        raise SolverError(
            f"q0 of problem(s) {bad} is inside a '{kind}' region (distance {distance:.4g} <= 0), "
            "where the strict barrier is only the solvers' finite extension, not a metric; start "
            "outside it."
        )
    return q0, qd0


def _rhs(metric: Metric, q: torch.Tensor, qd: torch.Tensor):
    qdd = metric.geodesic_acceleration(q, qd)
    if not bool(torch.isfinite(qdd).all()):
        raise SolverError(
            "the geodesic acceleration became non-finite during integration (the curve reached "
            "a region boundary or the metric is singular); shorten the duration or the step."
        )
    return qd, qdd


def integrate_rk4(
    metric: Metric, q0: torch.Tensor, qd0: torch.Tensor, duration: float = 1.0, steps: int = 100
) -> GeodesicTrajectory:
    """Fixed-step RK4 over [0, duration] with ``steps`` steps. Values only: no gradient flows
    through the integration (q0 and qd0 are detached)."""
    q, qd = _check(metric, q0, qd0, duration)
    if isinstance(steps, bool) or not isinstance(steps, numbers.Integral) or steps < 1:
        raise SolverError(f"steps must be an integer >= 1, got {steps!r}.")
    h = duration / steps
    qs, qds = [q], [qd]
    for _ in range(steps):
        k1 = _rhs(metric, q, qd)
        k2 = _rhs(metric, q + 0.5 * h * k1[0], qd + 0.5 * h * k1[1])
        k3 = _rhs(metric, q + 0.5 * h * k2[0], qd + 0.5 * h * k2[1])
        k4 = _rhs(metric, q + h * k3[0], qd + h * k3[1])
        q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd = qd + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        qs.append(q)
        qds.append(qd)
    times = torch.linspace(0.0, duration, steps + 1, dtype=torch.float64)
    return GeodesicTrajectory(times, torch.stack(qs, 1), torch.stack(qds, 1), steps)


# Dormand-Prince 5(4) tableau
_A = [
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
]
_B5 = [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0]
_B4 = [5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40]


def integrate_adaptive(
    metric: Metric,
    q0: torch.Tensor,
    qd0: torch.Tensor,
    duration: float = 1.0,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_steps: int = 10_000,
    initial_step: float | None = None,
) -> GeodesicTrajectory:
    """Adaptive Dormand-Prince 5(4); the error norm is the max over the batch. Values only: no
    gradient flows through the integration (q0 and qd0 are detached)."""
    q, qd = _check(metric, q0, qd0, duration)
    if initial_step is not None and not (math.isfinite(initial_step) and initial_step > 0):
        raise SolverError(f"initial_step must be a finite number > 0 (s), got {initial_step!r}; or leave it None.")
    t, h = 0.0, initial_step if initial_step is not None else duration / 50
    times, qs, qds = [0.0], [q], [qd]
    rejected = accepted = 0
    while t < duration - 1e-15:
        if accepted + rejected >= max_steps:
            raise SolverError(
                f"adaptive integration needed more than {max_steps} steps (t = {t:.4g} of "
                f"{duration}); loosen rtol/atol or raise max_steps."
            )
        h = min(h, duration - t)
        ks: list[tuple[torch.Tensor, torch.Tensor]] = []
        for i in range(7):
            dq = sum((a * k[0] for a, k in zip(_A[i], ks, strict=False)), torch.zeros_like(q))
            dqd = sum((a * k[1] for a, k in zip(_A[i], ks, strict=False)), torch.zeros_like(q))
            ks.append(_rhs(metric, q + h * dq, qd + h * dqd))
        q5 = q + h * sum(b * k[0] for b, k in zip(_B5, ks, strict=True))
        qd5 = qd + h * sum(b * k[1] for b, k in zip(_B5, ks, strict=True))
        q4 = q + h * sum(b * k[0] for b, k in zip(_B4, ks, strict=True))
        qd4 = qd + h * sum(b * k[1] for b, k in zip(_B4, ks, strict=True))
        scale = atol + rtol * torch.maximum(torch.cat([q, qd], -1).abs(), torch.cat([q5, qd5], -1).abs())
        err = float(((torch.cat([q5 - q4, qd5 - qd4], -1) / scale) ** 2).mean(-1).sqrt().max())
        if err <= 1.0:
            t += h
            q, qd = q5, qd5
            times.append(t)
            qs.append(q)
            qds.append(qd)
            accepted += 1
        else:
            rejected += 1
        h = h * min(5.0, max(0.2, 0.9 * (1.0 / max(err, 1e-16)) ** 0.2))
    return GeodesicTrajectory(
        torch.tensor(times, dtype=torch.float64),
        torch.stack(qs, 1),
        torch.stack(qds, 1),
        accepted,
        rejected,
    )
