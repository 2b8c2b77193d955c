"""Boundary-value geodesics: cubic splines minimising the discretised curve energy (Sec. V).

For start q_i, goal q_f and K free control points c, the spline zeta(t; c) (not-a-knot,
fixed ends) minimises

    E(c) = sum_k 1/2 zeta'(t_k)^T G(zeta(t_k)) zeta'(t_k) / N,   t_k = (k + 1/2) / N,

by a batched L-BFGS with one history and one backtracking (Armijo) line search per problem,
so B independent problems solve in one call as they would alone: the same steps, up to
rounding in the batched products (1e-9 on smooth problems; a rough barrier energy can turn a
last-bit difference into another local minimum: the table scene's inverse-barrier path ends at
energy 185.5 alone and 184.6 batched with a second copy). Energies and gradients come from
torch autograd in float64; the backward pass runs only for accepted trial steps. The
initial inverse Hessian is the Gauss-Newton one of the metric frozen at the current samples,
H = sum_k w_k (a_k a_k^T) (x) G(zeta(t_k)) (:func:`_gauss_newton_preconditioner`).
A problem whose line search finds no acceptable step, or stalls, starts again from an empty
memory (up to ``restarts`` times) before it counts as converged.

Infeasible initial guesses (the straight line through a table) are first restored: a rank-one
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
import numbers
import time
from dataclasses import dataclass, replace

import torch

from geodesic_transfer.errors import SolverError
from geodesic_transfer.geodesics.constraints import Constraints, constraints_from_metric
from geodesic_transfer.geodesics.spline import CubicSpline, spline_basis
from geodesic_transfer.metrics.base import Metric
from geodesic_transfer.robot.chain import shared_kinematics


@dataclass(frozen=True)
class SolverSettings:
    """Discretisation and optimiser settings of :func:`solve_geodesic`."""

    num_control_points: int = 6  # K
    num_samples: int = 32  # N energy samples
    max_iterations: int = 150
    energy_tolerance: float = 1e-6  # stop when |dE| <= tol * max(1, E)
    gradient_tolerance: float = 1e-8  # or when max |dE/dc| <= tol
    # or when two steps in a row needed 6 or more halvings and each gained less than
    # stall_tolerance x E: the energy is not smooth there (a crease where the closest features
    # of two bodies switch) and further progress costs many evaluations for little; the
    # energy can end up to ~10 x stall_tolerance higher (measured: 3.5e-4 on a creased
    # quadratic, 2.1e-6 on the table scene's exponential-barrier path, 28 instead of 30
    # iterations); 0 disables the rule
    stall_tolerance: float = 1e-4
    history: int = 8  # L-BFGS memory
    # times a problem whose line search failed or stalled starts again from an empty memory
    # (the preconditioned gradient) before it counts as converged: curvature pairs gathered
    # across a crease can point the quasi-Newton step into a dead end (measured on the table
    # scene with damping 3e-2: "no further descent step" at E = 535 where a fresh step gains
    # 103; with the default damping, ten initial guesses ended at median energy 208 instead
    # of 224 and never higher than without restarts)
    restarts: int = 2
    max_line_search: int = 25
    dense_factor: int = 10  # certification samples = dense_factor * num_samples
    initial_perturbation: float = 1e-3  # breaks the symmetry of a path through a region centre
    refinements: int = 2  # times N is doubled when the dense check finds a violation
    restoration_margin: float = 0.01  # phase-1 target clearance of every sample (m or rad)
    guard_margin: float = 0.002  # phase-2 steps may not bring a sample closer than this
    # initial guesses per problem, solved as one batch; the best is kept (certified and
    # converged first, then the lowest energy). Start j bends the straight line by
    # initial_perturbation x (1, -1, 2, -2, 1/2, -1/2, 4, -4, ...)[j]: the barrier energy has
    # several local minima and which one a start reaches can hinge on that bend
    starts: int = 1

    def __post_init__(self):
        for name in (
            "num_control_points",
            "num_samples",
            "max_iterations",
            "history",
            "max_line_search",
            "dense_factor",
            "refinements",
            "restarts",
            "starts",
        ):
            value, least = getattr(self, name), 0 if name in ("refinements", "restarts") else 1
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least:
                raise SolverError(f"SolverSettings.{name} must be an integer >= {least}, got {value!r}.")
        for name in (
            "energy_tolerance",
            "gradient_tolerance",
            "stall_tolerance",
            "restoration_margin",
            "guard_margin",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0 <= value < math.inf:
                raise SolverError(f"SolverSettings.{name} must be a finite number >= 0, got {value!r}.")
        value = self.initial_perturbation
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
            raise SolverError(
                f"SolverSettings.initial_perturbation must be a finite number, got {self.initial_perturbation!r}."
            )
        if self.starts > 1 and self.initial_perturbation == 0:
            raise SolverError(
                f"SolverSettings.starts={self.starts} needs initial_perturbation != 0 (the starts "
                "differ only in the bend of the initial guess)."
            )
        if self.dense_factor < 10 or self.dense_factor % 2:
            raise SolverError(
                f"SolverSettings.dense_factor={self.dense_factor}: certification needs an even factor of "
                "at least 10 x the optimisation samples (even, so that the line-search guard's "
                "2 N + 1 samples are among the dense check's)."
            )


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


@dataclass
class _LbfgsResult:
    x: torch.Tensor
    f: torch.Tensor
    iterations: torch.Tensor
    converged: torch.Tensor
    reasons: list
    history: list


def _minimise(
    energy, x, settings: SolverSettings, callback, iteration_offset: int, precondition=None, screen=None
) -> _LbfgsResult:
    """Batched L-BFGS: independent histories and Armijo backtracking per problem.

    ``energy(x, idx)`` returns the energies (n,) of the problems ``idx`` at x (n, dim), a
    function that gives their gradients (n, dim) (called only when a trial step is accepted,
    so rejected steps cost no backward pass) and per-problem auxiliary data (n, ...) or None.
    ``precondition(v, aux)`` applies the initial inverse-Hessian H0 at the current iterate,
    whose auxiliary data it gets (default: identity); H0 is scaled each iteration by
    s.y / (y.H0 y). ``screen(x, p, step, idx, limit)``, optional, tells how many of the next
    trial steps step 2^-j (j < limit) along p the energy would refuse (n,), so the
    backtracking skips them unevaluated.
    """
    precondition = precondition or (lambda v, aux: v)
    B, n = x.shape
    everyone = torch.arange(B, device=x.device)
    f, gradient, aux = energy(x, everyone)
    g = gradient()
    if not bool(torch.isfinite(f).all()) or not bool(torch.isfinite(g).all()):
        bad = torch.nonzero(~torch.isfinite(f) | ~torch.isfinite(g).all(-1)).flatten().tolist()
        raise SolverError(
            f"the initial guess of problem(s) {bad} has a non-finite energy or gradient "
            f"(energy {f[bad[0]].item()}); check the metric parameters (barrier floor, sigma) "
            "and the end points."
        )
    m = settings.history
    S = torch.zeros(B, m, n, dtype=x.dtype, device=x.device)
    Y = torch.zeros_like(S)
    rho = torch.zeros(B, m, dtype=x.dtype, device=x.device)
    active = torch.ones(B, dtype=torch.bool, device=x.device)
    converged = torch.zeros(B, dtype=torch.bool, device=x.device)
    iterations = torch.zeros(B, dtype=torch.long, device=x.device)
    reasons = ["max_iterations"] * B
    history = [f.clone()]
    stalling = torch.zeros(B, dtype=torch.bool, device=x.device)
    restarted = torch.zeros(B, dtype=torch.long, device=x.device)
    slot = 0
    for it in range(settings.max_iterations):
        # two-loop recursion, vectorised over problems; empty slots have rho = 0 and S = Y = 0,
        # and a slot empty for every problem is skipped (it would add exact zeros)
        filled = (rho != 0).any(0).tolist()
        q = g.clone()
        order = [(slot - 1 - j) % m for j in range(m)]
        S_j, Y_j, rho_j = S.unbind(1), Y.unbind(1), rho.unbind(1)
        alphas = {}
        for j in order:
            if filled[j]:
                alphas[j] = a = rho_j[j] * (S_j[j] * q).sum(-1)
                q = q - a[:, None] * Y_j[j]
        newest = order[0]
        sy = (S_j[newest] * Y_j[newest]).sum(-1)
        yHy = (Y_j[newest] * precondition(Y_j[newest], aux)).sum(-1)
        gamma = torch.where(rho_j[newest] > 0, sy / yHy.clamp(min=1e-300), 1.0)
        r = gamma[:, None] * precondition(q, aux)
        for j in reversed(order):
            if filled[j]:
                b = rho_j[j] * (Y_j[j] * r).sum(-1)
                r = r + S_j[j] * (alphas[j] - b)[:, None]
        p = -r
        slope = (p * g).sum(-1)
        not_descent = slope >= 0
        p = torch.where(not_descent[:, None], -g, p)
        slope = torch.where(not_descent, -(g * g).sum(-1), slope)
        step = torch.ones(B, dtype=x.dtype, device=x.device)
        pending = active.clone()
        accepted = torch.zeros(B, dtype=torch.bool, device=x.device)
        tries = torch.zeros(B, dtype=torch.long, device=x.device)  # trial steps spent, max_line_search each
        x_new, f_new, g_new = x.clone(), f.clone(), g.clone()
        aux_new = None if aux is None else aux.clone()
        while True:
            if screen is not None and bool(pending.any()):  # steps known to be refused: skipped
                idx = torch.nonzero(pending).flatten()
                skip = screen(x[idx], p[idx], step[idx], idx, settings.max_line_search - tries[idx])
                step[idx] = step[idx] * torch.pow(2.0, -skip.to(x.dtype))
                tries[idx] += skip
                pending &= tries < settings.max_line_search
            if not bool(pending.any()):
                break
            trial = x + step[:, None] * p
            idx = torch.nonzero(pending).flatten()  # evaluate only the problems still searching
            f_t, g_t = torch.full_like(f, torch.inf), torch.zeros_like(g)
            f_t[idx], gradient, aux_t = energy(trial[idx], idx)
            ok = pending & torch.isfinite(f_t) & (f_t <= f + 1e-4 * step * slope)
            if bool(ok.any()):
                g_t[idx] = gradient()
                if aux_new is not None:
                    take = torch.nonzero(ok[idx]).flatten()
                    aux_new[idx[take]] = aux_t[take]
            nan = pending & torch.isnan(f_t) | ok & torch.isnan(g_t).any(-1)
            if bool(nan.any()):
                raise SolverError(
                    f"NaN energy or gradient at iteration {iteration_offset + it} for problem(s) "
                    f"{torch.nonzero(nan).flatten().tolist()}; the metric produced NaN (check the "
                    "barrier parameters and the distance provider)."
                )
            x_new = torch.where(ok[:, None], trial, x_new)
            f_new = torch.where(ok, f_t, f_new)
            g_new = torch.where(ok[:, None], g_t, g_new)
            accepted |= ok
            tries += pending.long()
            pending = pending & ~ok
            step = torch.where(pending, step * 0.5, step)
            pending &= tries < settings.max_line_search
        failed = active & ~accepted  # no acceptable step: at the precision limit
        moved = active & ~failed
        s_vec, y_vec = x_new - x, g_new - g
        sy_new = (s_vec * y_vec).sum(-1)
        good = moved & (sy_new > 1e-12 * (s_vec.norm(dim=-1) * y_vec.norm(dim=-1)).clamp(min=1e-300))
        S[:, slot] = torch.where(good[:, None], s_vec, S[:, slot])
        Y[:, slot] = torch.where(good[:, None], y_vec, Y[:, slot])
        rho[:, slot] = torch.where(good, 1.0 / sy_new.clamp(min=1e-300), rho[:, slot])
        slot = (slot + 1) % m
        change = (f - f_new).abs()
        x, f, g, aux = x_new, f_new, g_new, aux_new
        iterations += active.long()
        small_change = moved & (change <= settings.energy_tolerance * f.abs().clamp(min=1.0))
        small_grad = active & (g.abs().max(-1).values <= settings.gradient_tolerance)
        short_gain = moved & (step <= 1.0 / 64) & (change <= settings.stall_tolerance * f.abs().clamp(min=1.0))
        stalled = short_gain & stalling  # twice in a row
        stalling = short_gain
        # a failed or stalled problem with restarts left forgets its curvature pairs instead
        retry = active & (stalled | failed) & ~small_change & ~small_grad & (restarted < settings.restarts)
        if bool(retry.any()):
            S[retry], Y[retry], rho[retry] = 0.0, 0.0, 0.0
            restarted += retry.long()
            stalling &= ~retry
            stalled, failed = stalled & ~retry, failed & ~retry
        done = active & (small_change | small_grad | stalled | failed)
        for b in torch.nonzero(done).flatten().tolist():
            converged[b] = True
            reasons[b] = (
                "converged (no further descent step)"
                if failed[b]
                else "converged"
                if small_change[b] or small_grad[b]
                else "converged (stalled: tiny gains from short steps)"
            )
            if restarted[b]:
                reasons[b] += f" after {int(restarted[b])} restart{'s' if restarted[b] > 1 else ''}"
        history.append(torch.where(active, f, torch.nan))
        active &= ~done
        if callback is not None:
            callback(iteration_offset + it, f.clone())
        if not bool(active.any()):
            break
    return _LbfgsResult(x, f, iterations, converged, reasons, history)


def solve_geodesic(
    metric: Metric,
    q_start: torch.Tensor,
    q_goal: torch.Tensor,
    settings: SolverSettings | None = None,
    *,
    initial_control_points: torch.Tensor | None = None,
    callback=None,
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
    """
    settings = settings or SolverSettings()
    if not isinstance(metric, Metric):
        raise SolverError(
            f"metric must be a Metric (e.g. KineticEnergyMetric(arm) + ...), got {type(metric).__name__}."
        )
    if not isinstance(settings, SolverSettings):
        raise SolverError(
            f"settings must be a SolverSettings, got {type(settings).__name__}; e.g. SolverSettings(num_samples=16)."
        )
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
    dev = q_i.device  # every tensor of the solve is created there
    K = settings.num_control_points

    if initial_control_points is None:
        x = _initial_control_points(q_i, q_f, K, settings.initial_perturbation).reshape(B, K * d)
    else:
        initial_control_points = _as_points(initial_control_points, "initial_control_points", batch=False)
        if initial_control_points.shape != (B, K, d):
            raise SolverError(
                f"initial_control_points has shape {tuple(initial_control_points.shape)}; "
                f"expected (B, K, d) = ({B}, {K}, {d})."
            )
        if not bool(torch.isfinite(initial_control_points).all()):
            raise SolverError("initial_control_points contains NaN or inf; pass finite joint values.")
        x = initial_control_points.reshape(B, K * d).clone()

    def make_energy(N: int):
        times = (torch.arange(N, dtype=torch.float64, device=dev) + 0.5) / N
        A0, A1, _ = spline_basis(K, times, device=dev)
        weights = torch.full((N,), 1.0 / N, dtype=torch.float64, device=dev)
        # the guard samples twice as densely as the energy, so that a step rarely tunnels
        # into a region between energy samples (which the dense check would then refine)
        A_guard = spline_basis(K, torch.linspace(0.0, 1.0, 2 * N + 1, dtype=torch.float64, device=dev), device=dev)[0]
        # per problem: the guard sample, check and region of the last refused step, tried first
        # next time, and whether :func:`screen` has already cleared it at the trial evaluated next
        suspect, suspect_check, suspect_region = (torch.full((B,), -1, dtype=torch.long, device=dev) for _ in range(3))
        cleared = torch.zeros(B, dtype=torch.bool, device=dev)

        def guard_knots(b: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
            """The guard samples (n, [J,] 2N + 1, d) of problems b (n,) at control points c
            (n, [J,] K d)."""
            lead = c.shape[:-1]
            ends = [q[b].reshape(len(b), *(1,) * (len(lead) - 1), 1, d).expand(*lead, 1, d) for q in (q_i, q_f)]
            return A_guard @ torch.cat([ends[0], c.reshape(*lead, K, d), ends[1]], -2)

        def energy(c: torch.Tensor, idx: torch.Tensor):
            n = len(idx)
            E = torch.full((n,), torch.inf, dtype=c.dtype, device=dev)
            go = torch.ones(n, dtype=torch.bool, device=dev)
            guarded = torch.nonzero(feasible[idx]).flatten() if strict.checks else idx[:0]
            if len(guarded):
                # interior line search: a feasible path may not step into a strict region; the
                # check comes first, so rejected trial steps cost no energy gradient
                with torch.no_grad():
                    b = idx[guarded]
                    tried_first = torch.where(cleared[b], -1, suspect[b])
                    cleared[b] = False
                    sample, check, region = strict.violation(
                        guard_knots(b, c[guarded]),
                        settings.guard_margin,
                        (tried_first, suspect_check[b], suspect_region[b]),
                    )
                    refused = sample >= 0
                    new = b[refused]
                    suspect[new], suspect_check[new], suspect_region[new] = (
                        sample[refused],
                        check[refused],
                        region[refused],
                    )
                    go[guarded] = ~refused
            sel = torch.nonzero(go).flatten()
            G = torch.zeros(n, N, d, d, dtype=c.dtype, device=dev)  # G at the samples: the preconditioner's
            if len(sel):
                c_go = c[sel].detach().requires_grad_(True)
                with torch.enable_grad():
                    m = len(sel)
                    knots = torch.cat([q_i[idx[sel], None], c_go.reshape(m, K, d), q_f[idx[sel], None]], 1)
                    E_go, G_go = metric.curve_energy(A0 @ knots, A1 @ knots, weights, return_metric=True)
                E[sel] = E_go.detach()
                G[sel] = G_go.detach()

            def gradient() -> torch.Tensor:  # the backward pass, only for accepted steps
                g = torch.zeros_like(c)
                if len(sel):
                    (g[sel],) = torch.autograd.grad(E_go.sum(), c_go)
                return g

            return E, gradient, G

        def screen(c: torch.Tensor, p: torch.Tensor, step: torch.Tensor, idx: torch.Tensor, limit: torch.Tensor):
            """How many of the trial steps step 2^-j (j < limit, (n,)) along p of problems idx
            their guard's suspect refuses, (n,): the guard would refuse each of them (the
            suspect's region is within the margin at one of its samples), so the line search
            skips them all for one evaluation of that region at every step. The suspect then
            passes at the first step not skipped, which its guard need not try again. The
            accepted steps stay those of a plain halving search, up to the rounding of a
            distance within ~1e-16 m of the margin (the suspect's region is evaluated alone;
            measured: identical paths on every shipped scene). The suspect's configurations
            come from all 2N + 1 guard samples of each trial, as the guard computes them."""
            skip = torch.zeros(len(idx), dtype=torch.long, device=dev)
            mine = torch.nonzero(feasible[idx] & (suspect[idx] >= 0)).flatten() if strict.checks else idx[:0]
            if len(mine) == 0:
                return skip
            b, J = idx[mine], int(limit[mine].max())
            with torch.no_grad():
                halvings = torch.arange(J, dtype=step.dtype, device=dev)
                steps = step[mine, None] * torch.pow(2.0, -halvings)  # exact: as repeated halving
                trials = c[mine, None] + steps[..., None] * p[mine, None]  # (m, J, K d)
                at = guard_knots(b, trials)[torch.arange(len(b), device=dev), :, suspect[b]]  # (m, J, d)
                refused = strict.suspect_refusals(
                    at, settings.guard_margin, suspect_check[b], suspect_region[b], cheapest=True
                )
            refused &= halvings[None] < limit[mine, None]
            skip[mine] = refused.long().cumprod(1).sum(1)
            cleared[b] = skip[mine] < limit[mine]
            return skip

        return energy, screen, _gauss_newton_preconditioner(A1[:, 1:-1], weights)

    def make_restoration(N: int):
        """Phase 1: sum_k sum_r relu(margin - d_r(zeta(t_k)))^2 plus a small Euclidean
        curve energy that keeps the spline smooth; zero once every sample has margin."""
        times = torch.linspace(0.0, 1.0, 2 * N + 1, dtype=torch.float64, device=dev)
        A0, A1, _ = spline_basis(K, times, device=dev)

        def penalty(c: torch.Tensor, idx: torch.Tensor):
            n, margin = len(idx), settings.restoration_margin

            def spline(c_):
                knots = torch.cat([q_i[idx, None], c_.reshape(n, K, d), q_f[idx, None]], 1)
                smooth = 1e-4 * (A1 @ knots).pow(2).sum((-1, -2)) / len(times)
                return (A0 @ knots).reshape(-1, d), smooth

            with torch.no_grad(), shared_kinematics():
                q, smooth = spline(c)
                depth = [torch.relu(margin - check.distances(q)) for check in strict.checks]
                P = sum(v.pow(2).sum(-1) for v in depth).reshape(n, -1).sum(-1) + smooth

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

    def strict_clearance(x_all: torch.Tensor, N: int) -> torch.Tensor:
        """Smallest distance to a strict region on the dense check, (B,) (+inf without)."""
        t = torch.linspace(0.0, 1.0, settings.dense_factor * N + 1, dtype=torch.float64, device=dev)
        with torch.no_grad():
            dense_q = CubicSpline(q_i, q_f, x_all.reshape(B, K, d)).positions(t).reshape(-1, d)
            return strict.clearance(dense_q).reshape(B, -1).min(-1).values

    def restore(x_all: torch.Tensor, which: torch.Tensor, N: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Phase 1 in chunks of 10 iterations, stopping as soon as every sample clears.
        Returns the control points and their dense strict clearance (B,)."""
        x_all = x_all.clone()
        penalty = make_restoration(N)
        chunk = replace(settings, max_iterations=10)
        clear = None
        for _ in range(max(1, settings.max_iterations // 10)):
            sub = torch.nonzero(which).flatten()
            if len(sub) == 0:
                break
            run = _minimise(lambda c, idx, sub=sub: penalty(c, sub[idx]), x_all[sub], chunk, None, 0)
            x_all[sub] = run.x
            clear = strict_clearance(x_all, N)
            which = which & (clear <= settings.restoration_margin / 2)
        return x_all, (strict_clearance(x_all, N) if clear is None else clear)

    N = settings.num_samples
    samples_of = torch.full((B,), N, dtype=torch.long, device=dev)
    feasible = torch.zeros(B, dtype=torch.bool, device=dev)  # guarded line search once restored
    energy, screen, precondition = make_energy(N)
    initial_energy = energy(x, torch.arange(B, device=dev))[0]
    clear = strict_clearance(x, N)
    if bool((clear <= 0).any()):
        x, clear = restore(x, clear <= 0, N)
    feasible = clear > settings.guard_margin
    history: list[torch.Tensor] = []
    iterations = torch.zeros(B, dtype=torch.long, device=dev)
    todo = torch.ones(B, dtype=torch.bool, device=dev)
    converged = torch.zeros(B, dtype=torch.bool, device=dev)
    reasons = [""] * B
    final_energy = initial_energy.clone()
    clearances: dict | None = None
    for refinement in range(settings.refinements + 1):
        dense_t = torch.linspace(0.0, 1.0, settings.dense_factor * N + 1, dtype=torch.float64, device=dev)
        sub = torch.nonzero(todo).flatten()  # only problems whose path still violates
        samples_of[sub] = N  # the energy samples each problem was last solved on
        run = _minimise(
            lambda c, idx, e=energy, sub=sub: e(c, sub[idx]),
            x[sub],
            settings,
            # the callback sees all B energies, also in a refinement round that solves a subset
            None if callback is None else (lambda it, f, sub=sub: callback(it, final_energy.index_copy(0, sub, f))),
            int(iterations.max()),
            precondition=precondition,
            screen=lambda c, p, step, idx, limit, s=screen, sub=sub: s(c, p, step, sub[idx], limit),
        )
        x[sub] = run.x
        final_energy[sub] = run.f
        iterations[sub] += run.iterations
        converged[sub] = run.converged
        for local, b in enumerate(sub.tolist()):
            reasons[b] = run.reasons[local] + (f" (N = {N})" if refinement else "")
        for h in run.history if not history else run.history[1:]:
            row = torch.full((B,), torch.nan, dtype=torch.float64, device=dev)
            row[sub] = h
            history.append(row)
        # the dense check of the problems solved in this round, on this round's grid; a problem
        # certified in an earlier round keeps that round's check (else certifying it would
        # depend on whether another problem of the batch needed a refinement)
        spline = CubicSpline(q_i[sub], q_f[sub], x[sub].reshape(len(sub), K, d))
        checked = _dense_clearances(spline, constraints, dense_t, len(sub), d)
        if clearances is None:  # the first round solves every problem
            clearances = checked
        else:
            for kind, value in checked.items():
                clearances[kind][sub] = value
        todo = torch.zeros(B, dtype=torch.bool, device=dev)  # refine only where a strict region is violated
        for kind in strict.kinds:
            todo[sub] |= checked[kind] <= 0
        if not bool(todo.any()) or refinement == settings.refinements:
            break
        N *= 2
        energy, screen, precondition = make_energy(N)
        x, clear = restore(x, todo, N)
        feasible = clear > settings.guard_margin
    for n in samples_of.unique().tolist():  # each problem on the samples its energy used
        group = torch.nonzero(samples_of == n).flatten()
        spline = CubicSpline(q_i[group], q_f[group], x[group].reshape(len(group), K, d))
        for local, count in _indefinite_samples(metric, spline, n).items():
            b = int(group[local])
            converged[b] = False  # no minimum of a curve energy: the metric is no metric there
            reasons[b] += (
                f"; the metric is not positive definite at {count} of the {n} energy samples (e.g. "
                "a logarithmic barrier is negative where the distance exceeds 1), so this is no "
                "geodesic: use another barrier or a smaller sigma"
            )
    certified = torch.ones(B, dtype=torch.bool, device=dev)
    for kind, value in clearances.items():
        violated = value <= 0
        certified &= ~violated
        for b in torch.nonzero(violated).flatten().tolist():
            reasons[b] += f"; path violates a '{kind}' region on the dense check (min distance {value[b].item():.4g})"
    for b in range(B):
        if not converged[b]:
            reasons[b] = reasons[b].replace(
                "max_iterations", f"not converged after {settings.max_iterations} iterations"
            )
    return GeodesicSolution(
        spline=CubicSpline(q_i, q_f, x.reshape(B, K, d).detach()),
        energy=final_energy,
        initial_energy=initial_energy,
        energy_history=torch.stack(history),
        iterations=iterations,
        converged=converged,
        certified=certified,
        min_clearance=clearances,
        reasons=tuple(reasons),
        settings=settings,
        seconds=time.perf_counter() - started,
    )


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


def _gauss_newton_preconditioner(a: torch.Tensor, weights: torch.Tensor):
    """H0 v = H^-1 v with H the energy Hessian for a metric frozen at the current samples:
    E = 1/2 sum_k w_k zeta'_k^T G_k zeta'_k is quadratic in the control points for constant
    G_k, with Hessian H = sum_k w_k (a_k a_k^T) (x) G_k, a_k row k of ``a`` (N, K), the
    interior part of the spline's derivative basis A1, and ``weights`` w (N,) those of the
    energy (Gauss-Newton: the curvature of G itself is left to the L-BFGS pairs). The G_k
    come with every energy evaluation (the ``aux`` of :func:`_minimise`), so H0 follows the
    iterate: (B, N, d, d) -> v (B, K d)."""
    cache: dict = {}
    K = a.shape[1]
    weighted = a * weights[:, None]

    def apply(v: torch.Tensor, G: torch.Tensor) -> torch.Tensor:
        if cache.get("key") is not G:
            B, _, d, _ = G.shape
            H = torch.einsum("ki,kj,bkxy->bixjy", weighted, a, G)
            eye = torch.eye(K * d, dtype=G.dtype, device=G.device)
            L, info = torch.linalg.cholesky_ex(H.reshape(B, K * d, K * d) + 1e-10 * eye)
            # a problem whose H is not numerically positive definite gets H0 = I
            cache["key"], cache["L"] = G, torch.where((info > 0)[:, None, None], eye, L)
        return torch.cholesky_solve(v[..., None], cache["L"])[..., 0]

    return apply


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


def _dense_clearances(spline: CubicSpline, constraints: Constraints, t, B: int, d: int) -> dict:
    with torch.no_grad():
        dense_q = spline.positions(t).reshape(-1, d)
        return {kind: value.reshape(B, -1).min(-1).values for kind, value in constraints.clearances(dense_q).items()}
