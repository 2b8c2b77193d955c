"""Batched L-BFGS: B independent minimisations in one call, each as it would run alone.

For an objective f: R^n -> R evaluated for B problems at once, iterate k of problem b
(all vectors of one problem; the batch axis leads every tensor) does:

* search direction p_k = -H_k g_k by the two-loop recursion over the last m pairs
      s_j = x_{j+1} - x_j,  y_j = g_{j+1} - g_j,  rho_j = 1 / (s_j . y_j),
  with initial inverse Hessian H_k^0 = gamma_k H0,  gamma_k = s_{k-1}.y_{k-1} / (y_{k-1}.H0 y_{k-1})
  (H0 the optional ``precondition``, default I); p_k = -g_k where p_k is no descent direction;
* backtracking (Armijo) line search: the first step alpha = 2^-j, j = 0, 1, ..., with
      f(x_k + alpha p_k) <= f(x_k) + 1e-4 alpha p_k . g_k
  (an infinite trial energy is refused, so an objective can forbid steps);
* a pair (s_k, y_k) is stored only when s_k . y_k > 1e-12 |s_k| |y_k| (curvature condition).

Stopping rules (per problem): |f_{k+1} - f_k| <= energy_tolerance max(1, |f|); or
max |g| <= gradient_tolerance; or two steps in a row of alpha <= 1/64 that each gained less
than stall_tolerance max(1, |f|) ("stalled"); or no acceptable step ("no further descent
step"). A problem that fails or stalls first forgets its pairs and goes on from the
preconditioned gradient, up to ``restarts`` times. Problems that stop leave the batch: the
objective is evaluated only for the problems still searching.

The objective ``f(x, idx)`` gets the iterates x (n, dim) of the problems ``idx`` (n,) and
returns their values (n,), a function giving their gradients (n, dim) (called only when a
trial step is accepted, so refused steps cost no backward pass) and per-problem auxiliary
data (n, ...) or None, which is handed to ``precondition``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import torch

from geodesic_transfer.errors import SolverError

Gradient = Callable[[], torch.Tensor]
#: x (n, dim), idx (n,) -> f (n,), gradient, auxiliary data (n, ...) or None
Objective = Callable[[torch.Tensor, torch.Tensor], tuple[torch.Tensor, Gradient, Any]]
#: v (B, dim), auxiliary data -> H0 v (B, dim)
Precondition = Callable[[torch.Tensor, Any], torch.Tensor]
#: x, p (n, dim), step (n,), idx (n,), limit (n,) -> trial steps to skip (n,)
Screen = Callable[[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]
#: iteration, f (B,)
Callback = Callable[[int, torch.Tensor], None]


class LbfgsOptions(Protocol):
    """What :func:`minimise` reads of its settings (:class:`LbfgsSettings`, or the geodesic
    solver's settings, which hold the same fields)."""

    @property
    def max_iterations(self) -> int: ...
    @property
    def energy_tolerance(self) -> float: ...
    @property
    def gradient_tolerance(self) -> float: ...
    @property
    def stall_tolerance(self) -> float: ...
    @property
    def history(self) -> int: ...
    @property
    def restarts(self) -> int: ...
    @property
    def max_line_search(self) -> int: ...


@dataclass(frozen=True)
class LbfgsSettings:
    """Settings of :func:`minimise` (see the module docstring for each rule)."""

    max_iterations: int = 150
    energy_tolerance: float = 1e-6
    gradient_tolerance: float = 1e-8
    stall_tolerance: float = 1e-4  # 0 disables the stall rule
    history: int = 8  # m, curvature pairs kept
    restarts: int = 2
    max_line_search: int = 25  # trial steps per iteration


@dataclass
class LbfgsResult:
    """Per problem (leading axis B): final iterate x (B, n), value f (B,), iterations used
    (B,), whether a stopping rule was met (B,), why it stopped, and f per iteration (a list
    of (B,), nan once a problem stopped)."""

    x: torch.Tensor
    f: torch.Tensor
    iterations: torch.Tensor
    converged: torch.Tensor
    reasons: list[str]
    history: list[torch.Tensor]


def _identity(v: torch.Tensor, aux: Any) -> torch.Tensor:
    return v


def restrict(objective: Objective, problems: torch.Tensor) -> Objective:
    """``objective`` seen by a minimisation of the problems ``problems`` (n,) of its batch:
    problem i of that minimisation is problem problems[i] of the objective."""
    return lambda x, idx: objective(x, problems[idx])


def restrict_screen(screen: Screen, problems: torch.Tensor) -> Screen:
    """``screen`` for a minimisation of the problems ``problems`` (n,), as :func:`restrict`."""
    return lambda x, p, step, idx, limit: screen(x, p, step, problems[idx], limit)


def minimise(
    objective: Objective,
    x: torch.Tensor,
    settings: LbfgsOptions,
    callback: Callback | None = None,
    iteration_offset: int = 0,
    precondition: Precondition | None = None,
    screen: Screen | None = None,
) -> LbfgsResult:
    """Minimise ``objective`` from x (B, n) for B problems at once.

    ``precondition(v, aux)`` applies H0 (v (B, n) -> (B, n)) at the current iterate, whose
    auxiliary data it gets. ``screen(x, p, step, idx, limit)``, optional, tells for the
    problems idx how many of the next trial steps step 2^-j (j < limit) along p the
    objective would refuse (n,), so the backtracking skips them unevaluated. ``callback(it,
    f (B,))`` runs after every iteration; ``iteration_offset`` is added to ``it`` (and to the
    iteration named in errors).
    """
    precondition = precondition or _identity
    B, n = x.shape
    everyone = torch.arange(B, device=x.device)
    f, gradient, aux = objective(x, everyone)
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
        p, slope = _direction(g, S, Y, rho, slot, precondition, aux)
        x_new, f_new, g_new, aux_new, step, accepted = _line_search(
            objective, x, f, g, aux, p, slope, active, settings.max_line_search, screen, iteration_offset + it
        )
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
    return LbfgsResult(x, f, iterations, converged, reasons, history)


def _direction(
    g: torch.Tensor,
    S: torch.Tensor,
    Y: torch.Tensor,
    rho: torch.Tensor,
    slot: int,
    precondition: Precondition,
    aux: Any,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The two-loop recursion p = -H g, vectorised over problems, and the slope p . g (B,);
    the gradient direction where p is no descent direction. Empty slots have rho = 0 and
    S = Y = 0, and a slot empty for every problem is skipped (it would add exact zeros)."""
    m = S.shape[1]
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
    return p, slope


def _line_search(
    objective: Objective,
    x: torch.Tensor,
    f: torch.Tensor,
    g: torch.Tensor,
    aux: Any,
    p: torch.Tensor,
    slope: torch.Tensor,
    active: torch.Tensor,
    max_line_search: int,
    screen: Screen | None,
    iteration: int,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, Any, torch.Tensor, torch.Tensor]:
    """Armijo backtracking by halving for the ``active`` problems along p: the new x, f, g,
    aux (the old ones where no step was accepted), the last step (B,) and which problems
    accepted one (B,)."""
    step = torch.ones(x.shape[0], dtype=x.dtype, device=x.device)
    pending = active.clone()
    accepted = torch.zeros_like(active)
    tries = torch.zeros(x.shape[0], dtype=torch.long, device=x.device)  # trial steps spent
    x_new, f_new, g_new = x.clone(), f.clone(), g.clone()
    aux_new = None if aux is None else aux.clone()
    while True:
        if screen is not None and bool(pending.any()):  # steps known to be refused: skipped
            idx = torch.nonzero(pending).flatten()
            skip = screen(x[idx], p[idx], step[idx], idx, max_line_search - tries[idx])
            step[idx] = step[idx] * torch.pow(2.0, -skip.to(x.dtype))
            tries[idx] += skip
            pending &= tries < max_line_search
        if not bool(pending.any()):
            break
        trial = x + step[:, None] * p
        idx = torch.nonzero(pending).flatten()  # evaluate only the problems still searching
        f_t, g_t = torch.full_like(f, torch.inf), torch.zeros_like(g)
        f_t[idx], gradient, aux_t = objective(trial[idx], idx)
        ok = pending & torch.isfinite(f_t) & (f_t <= f + 1e-4 * step * slope)
        if bool(ok.any()):
            g_t[idx] = gradient()
            if aux_new is not None and aux_t is not None:
                take = torch.nonzero(ok[idx]).flatten()
                aux_new[idx[take]] = aux_t[take]
        nan = pending & torch.isnan(f_t) | ok & torch.isnan(g_t).any(-1)
        if bool(nan.any()):
            raise SolverError(
                f"NaN energy or gradient at iteration {iteration} for problem(s) "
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
        pending &= tries < max_line_search
    return x_new, f_new, g_new, aux_new, step, accepted
