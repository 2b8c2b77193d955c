"""Time-optimal retiming of geodesic paths within velocity, acceleration and torque limits.

A geodesic is a path zeta(s), s in [0, 1]: the cubic spline through its knots
(:mod:`~geodesic_transfer.geodesics.spline`, not-a-knot), which is exactly what
``toppra.SplineInterpolator`` builds from the same knots (scipy's not-a-knot spline). TOPP-RA
(Pham & Pham 2018, the ``toppra`` library) finds the fastest path velocity sd(s) >= 0 with

    |zeta'(s) sd| <= v_max,   |zeta'(s) sdd + zeta''(s) sd^2| <= a_max,
    |tau(zeta, zeta' sd, zeta' sdd + zeta'' sd^2)| <= tau_max     (tau: inverse dynamics)

at its grid points, with sdd constant between them (s(t) piecewise quadratic). Only the
timing changes: q(t) = zeta(s(t)) stays on the geodesic.

Boundaries between consecutive geodesics: their tangents differ (a kink in joint space), so
a trajectory that keeps the path can only be continuous in velocity if it stops there
(qd = zeta' sd with sd = 0). :func:`retime_geodesics` therefore stops at every key pose;
``boundary="free"`` passes the keys at the fastest feasible path velocity instead, a lower
bound on the duration of any blending (which would have to leave the path), kept to measure
what stopping costs.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
import torch
from toppra.constraint import DiscretizationType
from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate
from toppra.parametrizer import ParametrizeConstAccel

from geodesic_transfer.errors import SolverError, TimingError
from geodesic_transfer.geodesics.spline import knot_times
from geodesic_transfer.robot.inverse_dynamics import InverseDynamics
from geodesic_transfer.timing.limits import DynamicLimits

BOUNDARIES = ("stop", "free")
DEFAULT_GRIDPOINTS = 200  # TOPP-RA grid on s in [0, 1]
CHECK_RATE = 500.0  # Hz: where the limits are checked after TOPP-RA (5x the usual sample rate)
STILL = 1e-12  # rad: a geodesic whose knots differ by less is still (0 s)
LIMIT_TOLERANCE = 2e-4  # a ratio up to 1 + this counts as within the limit


@dataclass(frozen=True)
class ExecutableTrajectory:
    """A retimed trajectory sampled at ``rate`` Hz: times (T,) s, q / qd / qdd / torque (T, d);
    ``segment_start`` (G,) the sample index at which each geodesic starts and
    ``segment_durations`` (G,) s. Each geodesic ends on its own sample (the next starts there:
    with ``boundary='stop'`` both have qd = 0 at it)."""

    times: torch.Tensor
    q: torch.Tensor
    qd: torch.Tensor
    qdd: torch.Tensor
    torque: torch.Tensor
    segment_start: torch.Tensor
    segment_durations: torch.Tensor
    retime_seconds: tuple[float, ...] = ()  # wall time of TOPP-RA per geodesic

    @property
    def duration(self) -> float:
        return float(self.times[-1])


class _BatchedTorqueConstraint(toppra.constraint.JointTorqueConstraint):
    """toppra's joint-torque constraint with its coefficients from one batched inverse-
    dynamics call (toppra's own calls ``inv_dyn`` three times per grid point):
    a = M zeta', b = M zeta'' + C(zeta, zeta') zeta', c = g; held at both ends of every grid
    interval (toppra's "interpolation" discretisation, far closer between grid points than
    collocation)."""

    def __init__(self, dynamics: InverseDynamics, effort: np.ndarray):
        super().__init__(None, np.stack([-effort, effort], 1), np.zeros(len(effort)), DiscretizationType.Interpolation)
        self.dynamics = dynamics

    def compute_constraint_params(self, path, gridpoints):
        p, ps, pss = (torch.as_tensor(f(gridpoints)) for f in (path.eval, path.evald, path.evaldd))
        zero = torch.zeros_like(p)
        with torch.no_grad():
            c = self.dynamics(p, zero, zero)
            a = self.dynamics(p, zero, ps) - c
            b = self.dynamics(p, ps, pss) - c
        dof = self.dof
        F = np.vstack([np.eye(dof), -np.eye(dof)])
        g = np.concatenate([self.tau_lim[:, 1], -self.tau_lim[:, 0]])
        return canlinear_colloc_to_interpolate(
            a.numpy(), b.numpy(), c.numpy(), F, g, None, None, gridpoints, identical=True
        )


class _Still:
    """The timing of a geodesic whose knots all coincide (an idle arm): no time, at rest."""

    def __init__(self, q: torch.Tensor):
        self.q = q.detach().double().numpy()
        self.duration = 0.0

    def __call__(self, t, order: int = 0) -> np.ndarray:
        return np.repeat(self.q[None] if order == 0 else np.zeros_like(self.q)[None], len(np.atleast_1d(t)), 0)


def toppra_path(knots: torch.Tensor) -> toppra.SplineInterpolator:
    """The geodesic through ``knots`` (K+2, d) as a toppra path on s in [0, 1]."""
    k = knots.shape[0] - 2
    return toppra.SplineInterpolator(knot_times(k).numpy(), knots.detach().double().numpy(), bc_type="not-a-knot")


def _constraints(limits: DynamicLimits, dynamics: InverseDynamics | None):
    v, a = limits.velocity.numpy(), limits.acceleration.numpy()
    out = [
        toppra.constraint.JointVelocityConstraint(np.stack([-v, v], 1)),
        toppra.constraint.JointAccelerationConstraint(np.stack([-a, a], 1), DiscretizationType.Interpolation),
    ]
    if limits.constrains_torque and dynamics is not None:
        out.append(_BatchedTorqueConstraint(dynamics, limits.effort.numpy()))
    return out


def _grid(gridpoints: int) -> np.ndarray:
    if gridpoints < 2:
        raise TimingError(f"gridpoints must be >= 2, got {gridpoints}.")
    return np.linspace(0.0, 1.0, int(gridpoints))


def _retime_once(
    knots: torch.Tensor,
    limits: DynamicLimits,
    dynamics: InverseDynamics | None,
    *,
    start_velocity: torch.Tensor | None = None,
    boundary: str = "stop",
    gridpoints: int = DEFAULT_GRIDPOINTS,
):
    if boundary not in BOUNDARIES:
        raise TimingError(f"boundary must be one of {', '.join(BOUNDARIES)}, got '{boundary}'.")
    path = toppra_path(knots)
    tangent = path.evald(np.array([0.0]))[0]
    if not np.linalg.norm(path.evald(np.linspace(0, 1, 11)), axis=-1).max() > 1e-12:
        raise SolverError("the path has zero length (start = goal); there is nothing to retime.")
    instance = toppra.algorithm.TOPPRA(
        _constraints(limits, dynamics), path, gridpoints=_grid(gridpoints), solver_wrapper="seidel"
    )
    sd_start = _path_velocity(start_velocity, tangent) if start_velocity is not None else 0.0
    sd_end = 0.0
    if boundary == "free":
        sd_start, sd_end = _fastest_boundary(instance, start_velocity is None, sd_start)
    instance.compute_parameterization(sd_start, sd_end)
    data = instance.problem_data
    if data.return_code != toppra.algorithm.ParameterizationReturnCode.Ok:
        if start_velocity is not None and sd_start > 0:
            controllable = instance.compute_controllable_sets(sd_end, sd_end)
            top = math.sqrt(max(float(controllable[0, 1]), 0.0))
            fastest = np.abs(tangent * top).max()
            raise SolverError(
                f"the start velocity is infeasible: along the path it is {sd_start:.4g} path units/s, "
                f"but at most {top:.4g} (largest joint speed {fastest:.4g}) can still be brought to the "
                "limits; start slower (or at rest)."
            )
        raise SolverError(f"TOPP-RA found no timing within the limits ({data.return_code.value}).")
    return ParametrizeConstAccel(path, data.gridpoints, data.sd_vec)


def retime_path(
    knots: torch.Tensor,
    limits: DynamicLimits,
    dynamics: InverseDynamics | None,
    *,
    start_velocity: torch.Tensor | None = None,
    boundary: str = "stop",
    gridpoints: int = DEFAULT_GRIDPOINTS,
):
    """TOPP-RA along one geodesic (knots (K+2, d)); returns the toppra trajectory (callable
    ``traj(t, order)``, ``traj.duration``). It starts at rest, or with ``start_velocity``
    (d,), which must point along the path (qd = zeta'(0) sd) and be feasible; it ends at
    rest (``boundary='stop'``) or as fast as feasible (``'free'``).

    TOPP-RA holds the limits at its grid points; between them a ratio may exceed 1 by a
    little (up to ~0.5 % at 100 points). The result is therefore checked at 500 Hz and, where
    a ratio r > 1 + LIMIT_TOLERANCE, retimed against that limit divided by r (at most
    3 times): the limits hold at every sample to LIMIT_TOLERANCE, never clipped."""
    scale = torch.ones(3, dtype=torch.float64)  # velocity, acceleration, effort
    for _ in range(4):
        scaled = replace(
            limits,
            velocity=limits.velocity * scale[0],
            acceleration=limits.acceleration * scale[1],
            effort=limits.effort * scale[2],
        )
        traj = _retime_once(
            knots, scaled, dynamics, start_velocity=start_velocity, boundary=boundary, gridpoints=gridpoints
        )
        t = np.linspace(0.0, float(traj.duration), max(int(traj.duration * CHECK_RATE), 2) + 1)
        ratios = _limit_ratios(traj, t, limits, dynamics)
        if float(ratios.max()) <= 1.0 + LIMIT_TOLERANCE:
            return traj
        scale = scale / torch.clamp(ratios, min=1.0) * (1.0 - LIMIT_TOLERANCE)
    raise SolverError(f"TOPP-RA's timing exceeds the limits by {float(ratios.max()) - 1:.2%} after 4 passes.")


def _limit_ratios(traj, t: np.ndarray, limits: DynamicLimits, dynamics) -> torch.Tensor:
    """max |qd| / v_max, max |qdd| / a_max, max |tau| / tau_max (0 without torques) at t."""
    q, qd, qdd = (torch.as_tensor(traj(t, k), dtype=torch.float64) for k in range(3))
    out = [(qd.abs() / limits.velocity).max(), (qdd.abs() / limits.acceleration).max()]
    if limits.constrains_torque and dynamics is not None:
        with torch.no_grad():
            out.append((dynamics(q, qd, qdd).abs() / limits.effort).max())
    else:
        out.append(torch.zeros((), dtype=torch.float64))
    return torch.stack(out)


def _fastest_boundary(instance, free_start: bool, sd_start: float) -> tuple[float, float]:
    """The largest end path velocity (bisection, 16 steps) from which the start remains
    controllable (at ``sd_start``, or at the fastest controllable one with ``free_start``)."""
    lo, hi = 0.0, math.sqrt(max(float(instance.compute_feasible_sets()[-1, 1]), 0.0))
    best = (
        (sd_start, 0.0)
        if not free_start
        else (math.sqrt(max(float(instance.compute_controllable_sets(0, 0)[0, 1]), 0.0)), 0.0)
    )
    for _ in range(16):
        mid = 0.5 * (lo + hi)
        K0 = instance.compute_controllable_sets(mid, mid)[0]
        start = math.sqrt(max(float(K0[1]), 0.0)) if free_start else sd_start
        if np.isfinite(K0).all() and K0[1] > 0 and K0[0] <= start**2 <= K0[1]:
            lo, best = mid, (start, mid)
        else:
            hi = mid
    return best


def _path_velocity(qd0: torch.Tensor, tangent: np.ndarray) -> float:
    v = torch.as_tensor(qd0, dtype=torch.float64).numpy().reshape(-1)
    if v.shape != tangent.shape or not np.isfinite(v).all():
        raise TimingError(f"start_velocity must be {tangent.shape[0]} finite joint velocities, got {v.tolist()}.")
    sd = float(v @ tangent / (tangent @ tangent))
    if np.linalg.norm(v - sd * tangent) > 1e-6 * (1.0 + np.linalg.norm(v)) or sd < 0:
        raise TimingError(
            "start_velocity does not point forward along the path (qd = zeta'(0) sd with sd >= 0): "
            "retiming keeps the path, so only its speed along it can be chosen."
        )
    return sd


def retime_geodesics(
    arm,
    knots: torch.Tensor,
    limits: DynamicLimits,
    rate: float,
    *,
    boundary: str = "stop",
    gridpoints: int = DEFAULT_GRIDPOINTS,
) -> ExecutableTrajectory:
    """Retime consecutive geodesics (knots (G, K+2, d)) and sample them at ``rate`` Hz, each
    from its own start; the torque is the inverse dynamics at the samples."""
    if not (math.isfinite(rate) and rate > 0):
        raise TimingError(f"rate must be finite and > 0 Hz, got {rate}.")
    dynamics = InverseDynamics(arm, limits.gravity)
    times, q, qd, qdd, starts, durations, seconds = [], [], [], [], [], [], []
    offset, length = 0.0, 0
    for g in range(knots.shape[0]):
        started = time.perf_counter()
        if float((knots[g] - knots[g, :1]).abs().max()) < STILL:  # start = goal: nothing to move
            traj = _Still(knots[g, 0])
        else:
            traj = retime_path(knots[g], limits, dynamics, boundary=boundary, gridpoints=gridpoints)
        seconds.append(time.perf_counter() - started)
        T = float(traj.duration)
        steps = int(math.floor(T * rate + 1e-9))
        t = np.arange(steps + 1) / rate
        if T - t[-1] > 1e-9 / rate:
            t = np.append(t, T)
        t[-1] = T
        first = 0 if g == 0 else 1  # the boundary sample is the previous geodesic's last
        starts.append(max(length - 1, 0))
        times.append(t[first:] + offset)
        q.append(traj(t[first:]))
        qd.append(traj(t[first:], 1))
        qdd.append(traj(t[first:], 2))
        offset += T
        length += len(t) - first
        durations.append(T)
    as_t = lambda x: torch.as_tensor(np.concatenate(x), dtype=torch.float64)  # noqa: E731
    Q, QD, QDD = as_t(q), as_t(qd), as_t(qdd)
    with torch.no_grad():
        torque = dynamics(Q, QD, QDD)
    return ExecutableTrajectory(
        as_t(times),
        Q,
        QD,
        QDD,
        torque,
        torch.tensor(starts, dtype=torch.long),
        torch.tensor(durations, dtype=torch.float64),
        tuple(seconds),
    )
