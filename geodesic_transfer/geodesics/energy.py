"""The discretised spline energy of B boundary-value problems, with its line-search guard.

For start q_i, goal q_f (B, d) and K free control points c (B, K d), the not-a-knot spline
zeta(t; c) with fixed ends has the energy

    E(c) = sum_k 1/2 zeta'(t_k)^T G(zeta(t_k)) zeta'(t_k) / N,   t_k = (k + 1/2) / N,

from torch autograd in float64 (the backward pass runs only when asked for, i.e. for
accepted trial steps). A problem marked :attr:`SplineEnergy.feasible` (restored, clear of
its strict regions) is *guarded*: a trial c whose spline brings any of 2N + 1 guard samples
within ``guard_margin`` of a strict region gets E = inf, so the line search keeps a feasible
path feasible. The guard samples twice as densely as the energy, so that a step rarely
tunnels into a region between energy samples (which the dense check would then refine).
The guard remembers per problem the sample, check and region of its last refusal (the
*suspect*), tries it first next time, and :meth:`SplineEnergy.screen` lets the line search
skip the trial steps the suspect alone refuses.

The initial inverse Hessian for L-BFGS is the Gauss-Newton one of the metric frozen at the
current samples (:func:`gauss_newton_preconditioner`).
"""

from __future__ import annotations

from collections.abc import Callable

import torch

from geodesic_transfer.geodesics.constraints import Constraints
from geodesic_transfer.geodesics.spline import spline_basis
from geodesic_transfer.metrics.base import Metric


class SplineEnergy:
    """E(c) of B problems q_i -> q_f (B, d) with K control points and N energy samples,
    guarded against the regions of ``strict`` (see the module docstring).

    Call it as ``energy(c, idx)`` for control points c (n, K d) of problems idx (n,): it
    returns E (n,) (inf where the guard refuses), a function giving dE/dc (n, K d) and G at
    the samples (n, N, d, d) (zero where refused), the auxiliary data of
    :attr:`precondition`. That is the objective of
    :func:`~geodesic_transfer.geodesics.lbfgs.minimise`.
    """

    def __init__(
        self,
        metric: Metric,
        q_start: torch.Tensor,
        q_goal: torch.Tensor,
        num_control_points: int,
        num_samples: int,
        strict: Constraints,
        guard_margin: float,
    ):
        self.metric, self.q_i, self.q_f, self.strict = metric, q_start, q_goal, strict
        self.K, self.N, self.guard_margin = num_control_points, num_samples, guard_margin
        B, self.d = q_start.shape
        dev = self.device = q_start.device
        times = (torch.arange(self.N, dtype=torch.float64, device=dev) + 0.5) / self.N
        self.A0, self.A1, _ = spline_basis(self.K, times, device=dev)
        self.weights = torch.full((self.N,), 1.0 / self.N, dtype=torch.float64, device=dev)
        guard_times = torch.linspace(0.0, 1.0, 2 * self.N + 1, dtype=torch.float64, device=dev)
        self.A_guard = spline_basis(self.K, guard_times, device=dev)[0]
        self.precondition = gauss_newton_preconditioner(self.A1[:, 1:-1], self.weights)
        self.feasible = torch.zeros(B, dtype=torch.bool, device=dev)  # guarded problems
        # per problem: the guard sample, check and region of the last refused step, tried first
        # next time, and whether :meth:`screen` has already cleared it at the trial evaluated next
        self.suspect, self.suspect_check, self.suspect_region = (
            torch.full((B,), -1, dtype=torch.long, device=dev) for _ in range(3)
        )
        self.cleared = torch.zeros(B, dtype=torch.bool, device=dev)

    def knots(self, b: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        """The spline's knots (n, K + 2, d) of problems b (n,) at control points c (n, K d)."""
        return torch.cat([self.q_i[b, None], c.reshape(len(b), self.K, self.d), self.q_f[b, None]], 1)

    def guard_samples(self, b: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        """The guard samples (n, [J,] 2N + 1, d) of problems b (n,) at control points c
        (n, [J,] K d)."""
        lead, d = c.shape[:-1], self.d
        ends = [q[b].reshape(len(b), *(1,) * (len(lead) - 1), 1, d).expand(*lead, 1, d) for q in (self.q_i, self.q_f)]
        return self.A_guard @ torch.cat([ends[0], c.reshape(*lead, self.K, d), ends[1]], -2)

    def __call__(
        self, c: torch.Tensor, idx: torch.Tensor
    ) -> tuple[torch.Tensor, Callable[[], torch.Tensor], torch.Tensor]:
        n, dev = len(idx), self.device
        E = torch.full((n,), torch.inf, dtype=c.dtype, device=dev)
        go = self._guard(c, idx)
        sel = torch.nonzero(go).flatten()
        G = torch.zeros(n, self.N, self.d, self.d, dtype=c.dtype, device=dev)
        c_go = c[sel].detach().requires_grad_(True)
        E_go = None
        if len(sel):
            with torch.enable_grad():
                knots = self.knots(idx[sel], c_go)
                E_go, G_go = self.metric.curve_energy(
                    self.A0 @ knots, self.A1 @ knots, self.weights, return_metric=True
                )
            E[sel] = E_go.detach()
            G[sel] = G_go.detach()

        def gradient() -> torch.Tensor:  # the backward pass, only for accepted steps
            g = torch.zeros_like(c)
            if E_go is not None:
                (g[sel],) = torch.autograd.grad(E_go.sum(), c_go)
            return g

        return E, gradient, G

    def _guard(self, c: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        """Which trials c (n, K d) of problems idx the guard lets through, (n,) bool: the
        feasible problems' trials must keep every guard sample beyond the margin. The check
        comes before the energy, so refused trial steps cost no energy evaluation."""
        go = torch.ones(len(idx), dtype=torch.bool, device=self.device)
        guarded = torch.nonzero(self.feasible[idx]).flatten() if self.strict.checks else idx[:0]
        if len(guarded) == 0:
            return go
        with torch.no_grad():
            b = idx[guarded]
            tried_first = torch.where(self.cleared[b], -1, self.suspect[b])
            self.cleared[b] = False
            sample, check, region = self.strict.violation(
                self.guard_samples(b, c[guarded]),
                self.guard_margin,
                (tried_first, self.suspect_check[b], self.suspect_region[b]),
            )
            refused = sample >= 0
            new = b[refused]
            self.suspect[new], self.suspect_check[new], self.suspect_region[new] = (
                sample[refused],
                check[refused],
                region[refused],
            )
            go[guarded] = ~refused
        return go

    def screen(
        self, c: torch.Tensor, p: torch.Tensor, step: torch.Tensor, idx: torch.Tensor, limit: torch.Tensor
    ) -> torch.Tensor:
        """How many of the trial steps step 2^-j (j < limit, (n,)) along p of problems idx
        their guard's suspect refuses, (n,): the guard would refuse each of them (the
        suspect's region is within the margin at one of its samples), so the line search
        skips them all for one evaluation of that region at every step. The suspect then
        passes at the first step not skipped, which its guard need not try again. The
        accepted steps stay those of a plain halving search, up to the rounding of a
        distance within ~1e-16 m of the margin (the suspect's region is evaluated alone).
        The suspect's configurations come from all 2N + 1 guard samples of each trial, as
        the guard computes them."""
        dev = self.device
        skip = torch.zeros(len(idx), dtype=torch.long, device=dev)
        mine = torch.nonzero(self.feasible[idx] & (self.suspect[idx] >= 0)).flatten() if self.strict.checks else idx[:0]
        if len(mine) == 0:
            return skip
        b, J = idx[mine], int(limit[mine].max())
        with torch.no_grad():
            halvings = torch.arange(J, dtype=step.dtype, device=dev)
            steps = step[mine, None] * torch.pow(2.0, -halvings)  # exact: as repeated halving
            trials = c[mine, None] + steps[..., None] * p[mine, None]  # (m, J, K d)
            at = self.guard_samples(b, trials)[torch.arange(len(b), device=dev), :, self.suspect[b]]  # (m, J, d)
            refused = self.strict.suspect_refusals(
                at, self.guard_margin, self.suspect_check[b], self.suspect_region[b], cheapest=True
            )
        refused &= halvings[None] < limit[mine, None]
        skip[mine] = refused.long().cumprod(1).sum(1)
        self.cleared[b] = skip[mine] < limit[mine]
        return skip


def gauss_newton_preconditioner(
    a: torch.Tensor, weights: torch.Tensor
) -> Callable[[torch.Tensor, torch.Tensor], torch.Tensor]:
    """H0 v = H^-1 v with H the energy Hessian for a metric frozen at the current samples:
    E = 1/2 sum_k w_k zeta'_k^T G_k zeta'_k is quadratic in the control points for constant
    G_k, with Hessian H = sum_k w_k (a_k a_k^T) (x) G_k, a_k row k of ``a`` (N, K), the
    interior part of the spline's derivative basis A1, and ``weights`` w (N,) those of the
    energy (Gauss-Newton: the curvature of G itself is left to the L-BFGS pairs). The G_k
    come with every energy evaluation (the objective's auxiliary data), so H0 follows the
    iterate: ``apply(v (B, K d), G (B, N, d, d)) -> (B, K d)``."""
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
