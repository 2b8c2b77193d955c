"""Time parameterisation of a solved path.

A geodesic has constant metric speed |qd|_G. The spline minimiser of the discretised energy
is close to that; ``reparameterize="arclength"`` makes it constant: with s(tau) the
normalised metric arc length (trapezoid rule on a dense grid), the path is traversed as
q(tau) with tau = s^-1(t / T) and dtau/dt = (L / T) / |zeta'(tau)|_G, so |dq/dt|_G = L / T
at every sample. Velocities and accelerations follow by the chain rule (d^2 tau / dt^2 by
finite differences of dtau/dt).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from geodesic_transfer.errors import SolverError
from geodesic_transfer.geodesics.spline import CubicSpline
from geodesic_transfer.metrics.base import Metric


@dataclass(frozen=True)
class TimedTrajectory:
    """Trajectory sampled at a fixed rate: times (T,), q / qd / qdd (B, T, d)."""

    times: torch.Tensor
    positions: torch.Tensor
    velocities: torch.Tensor
    accelerations: torch.Tensor

    def velocity_limit_ratio(self, velocity_limits: torch.Tensor) -> torch.Tensor:
        """max_t,i |qd_i(t)| / vmax_i per path (B,); > 1 means a URDF limit is exceeded."""
        vmax = torch.as_tensor(velocity_limits, dtype=self.velocities.dtype)
        return (self.velocities.abs() / vmax).flatten(1).max(-1).values


def time_parameterize(
    spline: CubicSpline,
    duration: float,
    rate: float,
    metric: Metric | None = None,
    reparameterize: str = "spline",
    grid: int = 2001,
) -> TimedTrajectory:
    """Sample the path at ``rate`` Hz over ``duration`` s (end point included).

    ``reparameterize``: "spline" keeps the spline's own parameter (t = tau T);
    "arclength" makes the metric speed constant (needs ``metric``).
    """
    if not duration > 0 or not rate > 0:
        raise SolverError(f"duration ({duration}) and rate ({rate}) must be > 0.")
    if reparameterize not in ("spline", "arclength"):
        raise SolverError(f"reparameterize must be 'spline' or 'arclength', got '{reparameterize}'.")
    # samples 1 / rate apart from 0, and the end point (a last, shorter step when duration is
    # not a multiple of 1 / rate)
    steps = int(math.floor(duration * rate + 1e-9))
    times = torch.arange(steps + 1, dtype=torch.float64) / rate
    if duration - float(times[-1]) > 1e-9 / rate:
        times = torch.cat([times, torch.tensor([duration], dtype=torch.float64)])
    times[-1] = duration
    s = times / duration
    if reparameterize == "spline":  # tau = t / duration: qd = v / duration, qdd = a / duration^2
        q, v, a = spline.evaluate(s)
        rate_of_tau = 1.0 / duration
        return TimedTrajectory(times, q, v * rate_of_tau, a * rate_of_tau**2)
    if metric is None:
        raise SolverError("reparameterize='arclength' needs the metric of the path.")
    B = spline.batch_size
    fine = torch.linspace(0.0, 1.0, grid, dtype=torch.float64)
    with torch.no_grad():
        qf, vf, _ = spline.evaluate(fine)
        speed = metric.norm(qf.reshape(-1, spline.dim), vf.reshape(-1, spline.dim)).reshape(B, grid)
    seg = 0.5 * (speed[:, 1:] + speed[:, :-1]) * (fine[1] - fine[0])
    arc = torch.cat([torch.zeros(B, 1, dtype=torch.float64), seg.cumsum(-1)], -1)
    length = arc[:, -1].clamp(min=1e-300)  # (B,) metric length L
    arc = arc / length[:, None]
    taus = torch.stack([interpolate(s, arc[b], fine) for b in range(B)])  # (B, T)
    positions, velocities, accelerations = [], [], []
    for b in range(B):
        q, v, a = spline.problem(b).evaluate(taus[b].clamp(0.0, 1.0))
        with torch.no_grad():
            speed_at = metric.norm(q[0], v[0]).clamp(min=1e-300)  # |zeta'(tau)|_G
        dtau = (length[b] / duration) / speed_at  # dtau/dt, so that |dq/dt|_G = L / T exactly
        ddtau = torch.gradient(dtau, spacing=(times,))[0]
        positions.append(q[0])
        velocities.append(v[0] * dtau[:, None])
        accelerations.append(a[0] * dtau[:, None] ** 2 + v[0] * ddtau[:, None])
    return TimedTrajectory(times, torch.stack(positions), torch.stack(velocities), torch.stack(accelerations))


def interpolate(x: torch.Tensor, xp: torch.Tensor, fp: torch.Tensor) -> torch.Tensor:
    """Piecewise-linear interpolation (numpy.interp) for increasing xp."""
    idx = torch.searchsorted(xp, x.clamp(float(xp[0]), float(xp[-1]))).clamp(1, len(xp) - 1)
    x0, x1 = xp[idx - 1], xp[idx]
    w = (x - x0) / (x1 - x0).clamp(min=1e-300)
    return fp[idx - 1] + w * (fp[idx] - fp[idx - 1])
