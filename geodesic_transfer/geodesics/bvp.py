"""Boundary-value geodesics: cubic splines minimising the discretised curve energy (Sec. V).

For start q_i, goal q_f and K free control points c, the spline zeta(t; c) (not-a-knot,
fixed ends) minimises

    E(c) = sum_k 1/2 zeta'(t_k)^T G(zeta(t_k)) zeta'(t_k) / N,   t_k = (k + 1/2) / N,

by the batched L-BFGS of :mod:`~geodesic_transfer.geodesics.lbfgs` (one history and one
backtracking line search per problem) on the guarded energy of
:class:`~geodesic_transfer.geodesics.energy.SplineEnergy`, so B independent problems solve
in one call as they would alone: the same steps, up to
rounding in the batched products (1e-9 on smooth problems; a rough barrier energy can turn a
last-bit difference into another local minimum: the table scene's inverse-barrier path ends at
energy 185.5 alone and 184.6 batched with a second copy). Energies and gradients come from
torch autograd in float64; the backward pass runs only for accepted trial steps. The
initial inverse Hessian is the Gauss-Newton one of the metric frozen at the current samples,
H = sum_k w_k (a_k a_k^T) (x) G(zeta(t_k))
(:func:`~geodesic_transfer.geodesics.energy.gauss_newton_preconditioner`).
A problem whose line search finds no acceptable step, or stalls, starts again from an empty
memory (up to ``restarts`` times) before it counts as converged.

Infeasible initial guesses (the straight line through a table) are first restored
(:mod:`~geodesic_transfer.geodesics.restoration`): a rank-one
barrier metric only penalises velocity TOWARDS a region, so a path lying inside a region and
moving along it would cost little. Phase 1 minimises sum relu(margin - d)^2 over the samples
until every sample clears every region, then phase 2 minimises the barrier energy, which
keeps a feasible path feasible (the barrier grows without bound at the boundary).

A solution is ``success`` only when the optimiser converged AND a dense check of the final
path (``dense_factor`` x N samples, default 10x) finds every region of the metric's own
barrier terms at positive distance: neither the barrier extension inside regions nor the
sparse energy samples can make a path that collides AT THOSE SAMPLES look successful. The
check is still a sampling: a region thinner than the dense spacing can lie between two of
them (on the table scene's inverse-barrier path no link origin moves more than 9 mm
between dense samples; the table is 4 cm thick).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import torch

from geodesic_transfer.errors import SolverError
from geodesic_transfer.geodesics.constraints import Constraints, constraints_from_metric
from geodesic_transfer.geodesics.energy import SplineEnergy
from geodesic_transfer.geodesics.lbfgs import LbfgsResult, minimise, restrict, restrict_screen
from geodesic_transfer.geodesics.restoration import restore, strict_clearance
from geodesic_transfer.geodesics.settings import SolverSettings
from geodesic_transfer.geodesics.spline import CubicSpline
from geodesic_transfer.metrics.base import Metric

__all__ = ["GeodesicSolution", "SolverSettings", "solve_geodesic", "start_factors"]


@dataclass(frozen=True)
class GeodesicSolution:
    """Result of a batched solve; every per-problem field has a leading batch axis B."""

    spline: CubicSpline
    energy: torch.Tensor  # (B,) final discretised energy
    initial_energy: torch.Tensor  # (B,) energy of the initial guess
    energy_history: torch.Tensor  # (I + 1, B) energy per iteration (nan once stopped)
    iterations: torch.Tensor  # (B,) iterations used
    converged: torch.Tensor  # (B,) optimiser converged
    certified: torch.Tensor  # (B,) dense check found all regions at positive distance
    min_clearance: dict  # kind -> (B,) smallest exact distance on the dense check
    reasons: tuple[str, ...]  # per problem: why it stopped / why it failed
    settings: SolverSettings
    seconds: float
    start_energies: torch.Tensor | None = None  # (B, starts) final energy of every start

    @property
    def success(self) -> torch.Tensor:
        return self.converged & self.certified

    def positions(self, t: torch.Tensor) -> torch.Tensor:
        return self.spline.positions(t)


def _as_points(value, name: str, batch: bool = True) -> torch.Tensor:
    """Joint values (a tensor, array or nested list) as a detached float64 tensor; with
    ``batch`` a single configuration (d,) becomes (1, d)."""
    try:
        q = torch.as_tensor(value.detach() if torch.is_tensor(value) else value, dtype=torch.float64)
    except (TypeError, ValueError, RuntimeError) as error:
        raise SolverError(f"{name} must be joint values (a tensor, array or list of numbers): {error}") from None
    return q[None] if batch and q.dim() == 1 else q


def _validate_endpoints(metric: Metric, q_i: torch.Tensor, q_f: torch.Tensor, constraints: Constraints):
    for name, q in (("start", q_i), ("goal", q_f)):
        if q.dim() != 2 or q.shape[-1] != metric.dof:
            raise SolverError(f"{name} has shape {tuple(q.shape)}; expected (B, {metric.dof}).")
        if not bool(torch.isfinite(q).all()):
            raise SolverError(f"{name} contains NaN or inf; pass finite joint values.")
    if q_i.shape != q_f.shape:
        raise SolverError(f"start {tuple(q_i.shape)} and goal {tuple(q_f.shape)} differ in shape.")
    for name, q in (("start", q_i), ("goal", q_f)):
        inside = constraints.first_inside(q)
        if inside is not None:
            kind, bad, distance = inside
            raise SolverError(
                f"the {name} configuration of problem(s) {bad} is inside a '{kind}' region "
                f"(distance {distance:.4g} <= 0); a geodesic under a barrier "
                "metric cannot start or end there. Move it out (e.g. clip to the joint "
                "limits or re-solve the IK with a margin)."
            )


def _initial_control_points(q_i, q_f, K, perturbation):
    """Straight line, bent by ``perturbation`` x |q_f - q_i| along a fixed generic direction
    orthogonal to it (deterministic per problem, so a batch equals a loop)."""
    c = CubicSpline.from_endpoints(q_i, q_f, K).control_points.clone()
    if perturbation != 0:
        d = q_i.shape[-1]
        delta = q_f - q_i
        perp = torch.cos(torch.arange(d, dtype=q_i.dtype, device=q_i.device) * 2.0 + 0.5).expand_as(delta)
        unit = delta / torch.linalg.norm(delta, dim=-1, keepdim=True).clamp(min=1e-12)
        perp = perp - (perp * unit).sum(-1, keepdim=True) * unit
        perp = perp / torch.linalg.norm(perp, dim=-1, keepdim=True).clamp(min=1e-12)
        tk = torch.arange(1, K + 1, dtype=q_i.dtype, device=q_i.device) / (K + 1)
        scale = perturbation * torch.linalg.norm(delta, dim=-1)  # (B,); < 0 bends the other way
        c = c + scale[:, None, None] * torch.sin(math.pi * tk)[None, :, None] * perp[:, None, :]
    return c


def solve_geodesic(
    metric: Metric,
    q_start: torch.Tensor,
    q_goal: torch.Tensor,
    settings: SolverSettings | None = None,
    *,
    initial_control_points: torch.Tensor | None = None,
    callback: Callable[[int, torch.Tensor], None] | None = None,
) -> GeodesicSolution:
    """Solve B boundary-value geodesic problems at once.

    When the dense check finds a violation, the number of energy samples N is doubled (up to
    ``settings.refinements`` times) and the optimisation continues from the current curve:
    a spline can tunnel through a region between sparse samples, not between dense ones.

    Args:
        metric: any :class:`Metric` (e.g. M + G_joint + G_obst).
        q_start, q_goal: (B, d) (or (d,)) end points; they must lie outside every region of
            the metric's barrier terms (else SolverError).
        initial_control_points: (B, K, d) initial guess (default: the straight line).
        callback: called as ``callback(iteration, energy (B,))`` after each iteration.

    Returns:
        a :class:`GeodesicSolution` whose per-problem fields lead with the batch axis B.
    """
    settings = settings or SolverSettings()
    _check_types(metric, settings)
    started = time.perf_counter()
    q_i, q_f = (_as_points(q, name) for q, name in ((q_start, "start"), (q_goal, "goal")))
    constraints = constraints_from_metric(metric)
    strict = constraints_from_metric(metric, strict_only=True)  # restored and guarded
    _validate_endpoints(metric, q_i, q_f, constraints)
    if settings.starts > 1:
        if initial_control_points is not None:
            raise SolverError(
                f"SolverSettings.starts={settings.starts} builds its own initial guesses; pass "
                "initial_control_points with starts=1."
            )
        return _solve_from_several_starts(metric, q_i, q_f, settings, callback)
    B, d = q_i.shape
    dev, K, N = q_i.device, settings.num_control_points, settings.num_samples  # every tensor is made on dev
    x = _initial_guess(q_i, q_f, settings, initial_control_points)  # (B, K d)

    energy = SplineEnergy(metric, q_i, q_f, K, N, strict, settings.guard_margin)
    outcome = _Outcome.start(energy(x, torch.arange(B, device=dev))[0], N)
    clear = strict_clearance(strict, q_i, q_f, x, settings.dense_factor * N)
    if bool((clear <= 0).any()):  # phase 1: an infeasible initial guess is restored first
        x, clear = restore(strict, q_i, q_f, x, clear <= 0, N, settings)
    energy.feasible = clear > settings.guard_margin  # phase 2 keeps these feasible
    todo = torch.ones(B, dtype=torch.bool, device=dev)
    for refinement in range(settings.refinements + 1):
        sub = torch.nonzero(todo).flatten()  # only problems whose path still violates
        run = minimise(
            restrict(energy, sub),
            x[sub],
            settings,
            None if callback is None else _report_all(callback, outcome.energy, sub),
            int(outcome.iterations.max()),
            precondition=energy.precondition,
            screen=restrict_screen(energy.screen, sub),
        )
        x[sub] = run.x
        outcome.add_round(sub, run, N, refinement)
        dense_t = torch.linspace(0.0, 1.0, settings.dense_factor * N + 1, dtype=torch.float64, device=dev)
        checked = _dense_clearances(
            CubicSpline(q_i[sub], q_f[sub], x[sub].reshape(len(sub), K, d)), constraints, dense_t
        )
        outcome.add_dense_check(sub, checked)
        todo = torch.zeros(B, dtype=torch.bool, device=dev)  # refine only where a strict region is violated
        for kind in strict.kinds:
            todo[sub] |= checked[kind] <= 0
        if not bool(todo.any()) or refinement == settings.refinements:
            break
        N *= 2
        energy = SplineEnergy(metric, q_i, q_f, K, N, strict, settings.guard_margin)
        x, clear = restore(strict, q_i, q_f, x, todo, N, settings)
        energy.feasible = clear > settings.guard_margin
    outcome.flag_indefinite(metric, q_i, q_f, x.reshape(B, K, d))
    return outcome.solution(CubicSpline(q_i, q_f, x.reshape(B, K, d).detach()), settings, time.perf_counter() - started)


@dataclass
class _Outcome:
    """What the rounds of :func:`solve_geodesic` gather per problem (B,): the energy,
    iterations, whether the optimiser converged and why it stopped, the energy history, the
    number of energy samples each problem was last solved on and its dense clearances."""

    initial_energy: torch.Tensor
    energy: torch.Tensor
    iterations: torch.Tensor
    converged: torch.Tensor
    reasons: list[str]
    samples_of: torch.Tensor
    history: list[torch.Tensor] = field(default_factory=list)
    clearances: dict[str, torch.Tensor] = field(default_factory=dict)

    @classmethod
    def start(cls, initial_energy: torch.Tensor, num_samples: int) -> _Outcome:
        B, dev = len(initial_energy), initial_energy.device
        return cls(
            initial_energy=initial_energy,
            energy=initial_energy.clone(),
            iterations=torch.zeros(B, dtype=torch.long, device=dev),
            converged=torch.zeros(B, dtype=torch.bool, device=dev),
            reasons=[""] * B,
            samples_of=torch.full((B,), num_samples, dtype=torch.long, device=dev),
        )

    def add_round(self, sub: torch.Tensor, run: LbfgsResult, num_samples: int, refinement: int) -> None:
        """The optimiser's result for the problems ``sub`` solved on ``num_samples`` samples."""
        B, dev = len(self.energy), self.energy.device
        self.samples_of[sub] = num_samples
        self.energy[sub] = run.f
        self.iterations[sub] += run.iterations
        self.converged[sub] = run.converged
        for local, b in enumerate(sub.tolist()):
            self.reasons[b] = run.reasons[local] + (f" (N = {num_samples})" if refinement else "")
        for h in run.history if not self.history else run.history[1:]:
            row = torch.full((B,), torch.nan, dtype=torch.float64, device=dev)
            row[sub] = h
            self.history.append(row)

    def add_dense_check(self, sub: torch.Tensor, checked: dict[str, torch.Tensor]) -> None:
        """The dense check of the problems solved in this round, on this round's grid; a
        problem certified in an earlier round keeps that round's check (else certifying it
        would depend on whether another problem of the batch needed a refinement)."""
        if not self.clearances:  # the first round solves every problem
            self.clearances = checked
        else:
            for kind, value in checked.items():
                self.clearances[kind][sub] = value

    def flag_indefinite(self, metric: Metric, q_i: torch.Tensor, q_f: torch.Tensor, c: torch.Tensor) -> None:
        """Unconverge the problems whose metric is indefinite at their energy samples (no
        minimum of a curve energy: the metric is no metric there); control points c (B, K, d)."""
        for n in self.samples_of.unique().tolist():  # each problem on the samples its energy used
            group = torch.nonzero(self.samples_of == n).flatten()
            for local, count in _indefinite_samples(metric, CubicSpline(q_i[group], q_f[group], c[group]), n).items():
                b = int(group[local])
                self.converged[b] = False
                self.reasons[b] += (
                    f"; the metric is not positive definite at {count} of the {n} energy samples (e.g. "
                    "a logarithmic barrier is negative where the distance exceeds 1), so this is no "
                    "geodesic: use another barrier or a smaller sigma"
                )

    def solution(self, spline: CubicSpline, settings: SolverSettings, seconds: float) -> GeodesicSolution:
        """Certify (every region of the dense check at positive distance) and finish the reasons."""
        certified = torch.ones(len(self.energy), dtype=torch.bool, device=self.energy.device)
        for kind, value in self.clearances.items():
            violated = value <= 0
            certified &= ~violated
            for b in torch.nonzero(violated).flatten().tolist():
                self.reasons[b] += (
                    f"; path violates a '{kind}' region on the dense check (min distance {value[b].item():.4g})"
                )
        for b in range(len(self.energy)):
            if not self.converged[b]:
                self.reasons[b] = self.reasons[b].replace(
                    "max_iterations", f"not converged after {settings.max_iterations} iterations"
                )
        return GeodesicSolution(
            spline=spline,
            energy=self.energy,
            initial_energy=self.initial_energy,
            energy_history=torch.stack(self.history),
            iterations=self.iterations,
            converged=self.converged,
            certified=certified,
            min_clearance=self.clearances,
            reasons=tuple(self.reasons),
            settings=settings,
            seconds=seconds,
        )


def _report_all(
    callback: Callable[[int, torch.Tensor], None], energy: torch.Tensor, sub: torch.Tensor
) -> Callable[[int, torch.Tensor], None]:
    """The callback of a round that solves the problems ``sub``: it sees all B energies, the
    others' as in ``energy`` (B,)."""
    return lambda it, f: callback(it, energy.index_copy(0, sub, f))


def _check_types(metric: Metric, settings: SolverSettings) -> None:
    if not isinstance(metric, Metric):
        raise SolverError(
            f"metric must be a Metric (e.g. KineticEnergyMetric(arm) + ...), got {type(metric).__name__}."
        )
    if not isinstance(settings, SolverSettings):
        raise SolverError(
            f"settings must be a SolverSettings, got {type(settings).__name__}; e.g. SolverSettings(num_samples=16)."
        )


def _initial_guess(
    q_i: torch.Tensor, q_f: torch.Tensor, settings: SolverSettings, initial_control_points: torch.Tensor | None
) -> torch.Tensor:
    """The initial control points (B, K d): the given ones (checked), or the bent straight line."""
    (B, d), K = q_i.shape, settings.num_control_points
    if initial_control_points is None:
        return _initial_control_points(q_i, q_f, K, settings.initial_perturbation).reshape(B, K * d)
    c = _as_points(initial_control_points, "initial_control_points", batch=False)
    if c.shape != (B, K, d):
        raise SolverError(f"initial_control_points has shape {tuple(c.shape)}; expected (B, K, d) = ({B}, {K}, {d}).")
    if not bool(torch.isfinite(c).all()):
        raise SolverError("initial_control_points contains NaN or inf; pass finite joint values.")
    return c.reshape(B, K * d).clone()


def start_factors(starts: int) -> list[float]:
    """Bend factors of the initial guesses: 1, -1, 2, -2, 1/2, -1/2, 4, -4, 1/4, ..."""
    factors, magnitudes = [], [1.0]
    while len(magnitudes) < starts:
        k = len(magnitudes)
        magnitudes.append(2.0 ** ((k + 1) // 2) if k % 2 else 2.0 ** -(k // 2))
    for m in magnitudes:
        factors += [m, -m]
    return factors[:starts]


def _solve_from_several_starts(metric, q_i, q_f, settings: SolverSettings, callback) -> GeodesicSolution:
    """``settings.starts`` initial guesses for each of the (checked) problems q_i, q_f (B, d)
    as one batch of S x B problems (start-major); per problem the best start is returned:
    among the certified and converged ones (if any) the lowest energy."""
    started = time.perf_counter()
    B, S, K = q_i.shape[0], settings.starts, settings.num_control_points
    guesses = torch.cat(
        [_initial_control_points(q_i, q_f, K, settings.initial_perturbation * f) for f in start_factors(S)]
    )
    every = solve_geodesic(
        metric,
        q_i.repeat(S, 1),
        q_f.repeat(S, 1),
        replace(settings, starts=1),
        initial_control_points=guesses,
        callback=None
        if callback is None
        else (lambda it, f: callback(it, f.reshape(S, B).nan_to_num(torch.inf).amin(0))),
    )
    energy = every.energy.reshape(S, B)
    good = (every.converged & every.certified).reshape(S, B)
    eligible = good | ~good.any(0, keepdim=True)  # no good start: the lowest energy of all
    pick = torch.where(eligible, energy, torch.inf).argmin(0)  # (B,)
    rows = pick * B + torch.arange(B, device=q_i.device)
    reasons = tuple(
        f"{every.reasons[r]} (start {int(j) + 1} of {S}; start energies "
        + ", ".join(f"{e:.6g}" for e in energy[:, b].tolist())
        + ")"
        for b, (r, j) in enumerate(zip(rows.tolist(), pick.tolist(), strict=True))
    )
    return GeodesicSolution(
        spline=CubicSpline(q_i, q_f, every.spline.control_points[rows]),
        energy=every.energy[rows],
        initial_energy=every.initial_energy[rows],
        energy_history=every.energy_history[:, rows],
        iterations=every.iterations[rows],
        converged=every.converged[rows],
        certified=every.certified[rows],
        min_clearance={kind: value[rows] for kind, value in every.min_clearance.items()},
        reasons=reasons,
        settings=settings,
        seconds=time.perf_counter() - started,
        start_energies=energy.T.clone(),
    )


def _indefinite_samples(metric: Metric, spline: CubicSpline, N: int) -> dict[int, int]:
    """Problem -> number of its N energy samples where G has a clearly negative eigenvalue,
    below -1e-10 x the largest magnitude (round-off of a huge barrier term on a positive
    semi-definite G stays far above that), for the problems with any. Every metric of this
    library is positive definite except where a logarithmic barrier turns negative (or a
    user's FunctionMetric). G is evaluated as in the energy, with gradients enabled (a
    user's metric may differentiate inside), and detached."""
    times = (torch.arange(N, dtype=torch.float64, device=spline.control_points.device) + 0.5) / N
    with torch.enable_grad():
        q = spline.positions(times).detach()
        B, _, d = q.shape
        G = metric.metric_tensor(q.reshape(B * N, d).requires_grad_(True)).detach()
    eig = torch.linalg.eigvalsh(0.5 * (G + G.transpose(-1, -2)))
    scale = eig.abs().amax(-1).clamp(min=1e-300)
    bad = (eig[..., 0] < -1e-10 * scale).reshape(B, N).sum(-1)
    return {b: int(n) for b, n in enumerate(bad.tolist()) if n}


def _dense_clearances(spline: CubicSpline, constraints: Constraints, t: torch.Tensor) -> dict[str, torch.Tensor]:
    """Smallest distance per kind of constraint (B,) of the B splines at the times t."""
    B, _, d = spline.control_points.shape
    with torch.no_grad():
        dense_q = spline.positions(t).reshape(-1, d)
        return {kind: value.reshape(B, -1).min(-1).values for kind, value in constraints.clearances(dense_q).items()}
