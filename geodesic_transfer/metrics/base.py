"""Riemannian metrics on joint space: a metric supplies G(q); everything else derives from it.

For a metric G(q) (B, d, d), symmetric positive definite:

* inner product  <u, v>_q = u^T G(q) v,  norm |v|_q = sqrt(<v, v>_q);
* curve energy   E = sum_k 1/2 qd_k^T G(q_k) qd_k w_k  and length L = sum_k |qd_k|_q w_k
  for samples q_k, velocities qd_k and quadrature weights w_k;
* Christoffel symbols of the second kind
      Gamma^i_jk = 1/2 G^il (d_k G_lj + d_j G_lk - d_l G_jk);
* geodesic acceleration  qdd = -Gamma(q)[qd, qd]
      = -G^-1 ( (dG[qd]) qd - 1/2 grad_q (qd^T G qd) ),
  computed with one forward-mode and one reverse-mode pass instead of all of dG.

Metrics add: ``M + G_joint + G_obst`` is a :class:`SumMetric`.

A metric whose barrier terms avoid regions declares them by :meth:`Metric.region_checks`:
exact signed distances q (M, d) -> (M, R), > 0 outside every region, which solvers use to
restore, guard and certify paths (a sum gathers its terms' regions; default: none).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch
from torch.func import jvp

from geodesic_transfer.errors import ConfigurationError, MetricError
from geodesic_transfer.robot.kinematics_cache import shared_kinematics

DistanceFn = Callable[[torch.Tensor], torch.Tensor]


@dataclass(frozen=True)
class RegionCheck:
    """Regions of one kind as exact signed distances, > 0 outside every region."""

    kind: str  # "joint_limits", "self", "obstacle", "configuration", ...
    distances: DistanceFn  # q (M, d) -> (M, R) exact signed distances (rad or m)
    cost: float = 1.0  # relative cost of one evaluation (cheap checks run first)
    # optional: q (M, d), regions (M,) -> (M,) the distance of region regions[m] at q[m], the
    # same values as ``distances`` but cheaper (a line-search guard's suspects name one region)
    region_distances: Callable[[torch.Tensor, torch.Tensor], torch.Tensor] | None = None

    def distances_of(self, q: torch.Tensor, regions: torch.Tensor) -> torch.Tensor:
        """The distance (M,) of region ``regions[m]`` at configuration ``q[m]``."""
        if self.region_distances is not None:
            return self.region_distances(q, regions)
        return self.distances(q).gather(1, regions[:, None])[:, 0]


class Metric(ABC):
    """A Riemannian metric on R^d. Subclasses implement :meth:`metric_tensor` only."""

    dof: int

    @abstractmethod
    def metric_tensor(self, q: torch.Tensor) -> torch.Tensor:
        """G(q): (B, d) -> (B, d, d)."""

    def __call__(self, q: torch.Tensor) -> torch.Tensor:
        """G(q), checked: (B, d) -> (B, d, d) and one configuration (d,) -> (d, d)."""
        self._check(q, single=True)
        single = q.dim() == 1
        G = self.metric_tensor(q[None] if single else q)
        return G[0] if single else G

    def region_checks(self, strict_only: bool = False) -> tuple[RegionCheck, ...]:
        """The regions this metric's barrier terms avoid, as exact checks (default: none).

        ``strict_only``: only those whose barrier tends to infinity at the boundary (the ones
        that promise avoidance; soft, e.g. exponential, terms are left out). A new metric type
        with regions overrides this.
        """
        return ()

    def fusion_key(self):
        """Terms of a :class:`SumMetric` with equal keys (not None) are evaluated together, by
        ``type(term).summed_metric_tensor(terms, q)``: the same sum in fewer passes (e.g.
        self-collision and obstacle regions under one barrier). None: evaluated alone."""
        return None

    @staticmethod
    def summed_metric_tensor(terms: Sequence[Metric], q: torch.Tensor) -> torch.Tensor:
        """G(q) (B, d, d) of the sum of ``terms`` of equal :meth:`fusion_key` (a type that fuses
        its terms overrides this with a single pass)."""
        G = terms[0].metric_tensor(q)
        for term in terms[1:]:
            G = G + term.metric_tensor(q)
        return G

    def __add__(self, other: Metric) -> SumMetric:
        if not isinstance(other, Metric):
            return NotImplemented
        return SumMetric([self, other])

    # --- derived quantities -------------------------------------------------------------------
    def _check(self, q: torch.Tensor, name: str = "q", single: bool = False) -> None:
        """q a floating-point tensor (B, d), or also (d,) with ``single``."""
        floating_point(q, name)
        if q.dim() not in ((1, 2) if single else (2,)) or q.shape[-1] != self.dof:
            shapes = f"(B, {self.dof}) or ({self.dof},)" if single else f"(B, {self.dof})"
            raise ConfigurationError(f"{name} has shape {tuple(q.shape)}; this metric expects {shapes}.")

    def _check_like(self, q: torch.Tensor, vectors: dict, dims: tuple[int, ...]) -> None:
        """q (..., d) with one of ``dims`` axes, and tangent vectors of q's shape and dtype (no
        broadcasting: a vector per configuration)."""
        floating_point(q)
        if q.dim() not in dims or q.shape[-1] != self.dof:
            expected = " or ".join({1: "(d,)", 2: "(B, d)", 3: "(B, N, d)"}[n] for n in dims)
            raise ConfigurationError(f"q has shape {tuple(q.shape)}; expected {expected} with d = {self.dof}.")
        for name, v in vectors.items():
            if not torch.is_tensor(v) or v.shape != q.shape or v.dtype != q.dtype:
                got = f"{tuple(v.shape)} {v.dtype}" if torch.is_tensor(v) else type(v).__name__
                raise ConfigurationError(f"{name} is {got}; give it q's shape and dtype, {tuple(q.shape)} {q.dtype}.")

    def inner(self, q: torch.Tensor, u: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
        """<u, v>_q = u^T G(q) v: (B,) for q, u, v (B, d); a 0-d tensor for (d,)."""
        return self._bilinear(q, {"u": u, "v": v})

    def norm(self, q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
        """|v|_q = sqrt(v^T G(q) v): (B,) for q, v (B, d); a 0-d tensor for (d,)."""
        return torch.sqrt(torch.clamp(self._bilinear(q, {"v": v}), min=0.0))

    def _bilinear(self, q: torch.Tensor, vectors: dict) -> torch.Tensor:
        """u^T G(q) v of the named vectors (u, v) or (v, v), checked against q."""
        self._check_like(q, vectors, (1, 2))
        single = q.dim() == 1
        if single:
            q, vectors = q[None], {k: v[None] for k, v in vectors.items()}
        u, v = vectors.get("u", vectors["v"]), vectors["v"]
        value = (u * (self.metric_tensor(q) @ v[..., None])[..., 0]).sum(-1)
        return value[0] if single else value

    def curve_energy(self, q: torch.Tensor, qd: torch.Tensor, weights: torch.Tensor, return_metric: bool = False):
        """E = sum_k 1/2 qd_k^T G(q_k) qd_k w_k for q, qd (B, N, d), weights (N,) -> (B,);
        with ``return_metric`` also G(q_k) (B, N, d, d)."""
        self._check_weights(q, qd, weights)
        B, N, d = q.shape
        G = self.metric_tensor(q.reshape(B * N, d))
        Gqd = torch.bmm(G, qd.reshape(B * N, d, 1)).reshape(B, N, d)  # bmm: fewer autograd nodes than @
        quadratic = (qd * Gqd).sum(-1)  # (B, N)
        energy = 0.5 * (quadratic * weights).sum(-1)
        return (energy, G.reshape(B, N, d, d)) if return_metric else energy

    def curve_length(self, q: torch.Tensor, qd: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
        """L = sum_k |qd_k|_{q_k} w_k for q, qd (B, N, d), weights (N,) -> (B,)."""
        self._check_weights(q, qd, weights)
        B, N, d = q.shape
        speed = self.norm(q.reshape(B * N, d), qd.reshape(B * N, d)).reshape(B, N)
        return (speed * weights).sum(-1)

    def _check_weights(self, q: torch.Tensor, qd: torch.Tensor, weights: torch.Tensor) -> None:
        self._check_like(q, {"qd": qd}, (3,))
        if not torch.is_tensor(weights) or weights.shape != q.shape[1:2] or not weights.is_floating_point():
            got = f"{tuple(weights.shape)} {weights.dtype}" if torch.is_tensor(weights) else type(weights).__name__
            raise ConfigurationError(
                f"weights is {got}; give one floating-point quadrature weight per sample, shape ({q.shape[1]},)."
            )

    def cholesky(self, q: torch.Tensor) -> torch.Tensor:
        """Lower Cholesky factor L of G(q) = L L^T, (B, d, d)."""
        return torch.linalg.cholesky(self.metric_tensor(q))

    def inverse_quadratic(self, q: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """u_r^T G(q)^-1 u_r for covectors u (B, R, d) -> (B, R), as |L^-1 u_r|^2."""
        y = torch.linalg.solve_triangular(self.cholesky(q), u.transpose(1, 2), upper=False)  # (B, d, R)
        return (y * y).sum(1)

    def inverse_diagonal(self, q: torch.Tensor) -> torch.Tensor:
        """diag(G(q)^-1), (B, d): the inverse quadratic of every coordinate axis."""
        L = self.cholesky(q)
        eye = torch.eye(self.dof, dtype=q.dtype, device=q.device).expand_as(L)
        L_inv = torch.linalg.solve_triangular(L, eye, upper=False)
        return (L_inv * L_inv).sum(1)

    def metric_derivative(self, q: torch.Tensor) -> torch.Tensor:
        """dG[b, i, j, k] = d G_ij / d q_k, (B, d, d, d), by forward-mode autograd."""
        self._check(q)
        eye = torch.eye(self.dof, dtype=q.dtype, device=q.device)
        cols = [jvp(self.metric_tensor, (q,), (eye[k].expand_as(q),))[1] for k in range(self.dof)]
        return torch.stack(cols, dim=-1)

    def christoffel(self, q: torch.Tensor) -> torch.Tensor:
        """Gamma[b, i, j, k] = Gamma^i_jk(q), (B, d, d, d)."""
        G = self.metric_tensor(q)
        dG = self.metric_derivative(q)  # [b, l, j, k] = d_k G_lj
        first_kind = 0.5 * (dG + dG.transpose(-1, -2) - dG.permute(0, 3, 1, 2).transpose(-1, -2))
        # first_kind[b, l, j, k] = 1/2 (d_k G_lj + d_j G_lk - d_l G_jk)
        return torch.einsum("bil,bljk->bijk", torch.linalg.inv(G), first_kind)

    def geodesic_acceleration(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """qdd = -Gamma(q)[qd, qd], (B, d): the geodesic equation's right-hand side (values only:
        the result carries no gradient)."""
        self._check(q)
        self._check(qd, "qd")
        if q.shape != qd.shape or q.dtype != qd.dtype:
            raise ConfigurationError(
                f"q {tuple(q.shape)} {q.dtype} and qd {tuple(qd.shape)} {qd.dtype} must have one shape and dtype."
            )
        if not bool(torch.isfinite(qd).all()):
            raise ConfigurationError("qd contains NaN or inf; pass finite velocities.")
        with torch.enable_grad():
            q_ = q.detach().requires_grad_(True)
            G, dG_qd = jvp(self.metric_tensor, (q_,), (qd.detach(),))[:2]
            quadratic = torch.einsum("bi,bij,bj->b", qd, G, qd).sum()
            (grad,) = torch.autograd.grad(quadratic, q_)
        rhs = torch.einsum("bij,bj->bi", dG_qd.detach(), qd) - 0.5 * grad
        return -torch.linalg.solve(G.detach(), rhs)


def floating_point(q: torch.Tensor, name: str = "q") -> torch.Tensor:
    """``q`` itself if it is a floating-point tensor; else a ConfigurationError (an integer q
    would cast a term's float limits, centres or radii to integers: silently wrong)."""
    if not torch.is_tensor(q) or not q.is_floating_point():
        what = f"dtype {q.dtype}" if torch.is_tensor(q) else f"type {type(q).__name__}"
        raise ConfigurationError(
            f"{name} has {what}; pass a floating-point torch tensor (float64 recommended), e.g. "
            f"torch.as_tensor({name}, dtype=torch.float64)."
        )
    return q


class SumMetric(Metric):
    """G(q) = sum_i G_i(q)."""

    terms: tuple[Metric, ...]

    def __init__(self, terms: list[Metric]):
        flat: list[Metric] = []
        for term in terms:
            flat.extend(term.terms if isinstance(term, SumMetric) else [term])
        dofs = {t.dof for t in flat}
        if len(dofs) != 1:
            raise MetricError(f"cannot add metrics of different dimensions {sorted(dofs)}.")
        self.terms = tuple(flat)
        self.dof = flat[0].dof

    def region_checks(self, strict_only: bool = False) -> tuple[RegionCheck, ...]:
        """The regions of every term, in the order of the terms."""
        return tuple(check for term in self.terms for check in term.region_checks(strict_only))

    def groups(self) -> list[tuple[Metric, ...]]:
        """The terms, with terms of equal :meth:`Metric.fusion_key` gathered into one group at
        the place of the first of them."""
        groups: dict = {}
        for i, term in enumerate(self.terms):
            key = term.fusion_key()
            groups.setdefault(("alone", i) if key is None else key, []).append(term)
        return [tuple(group) for group in groups.values()]

    def metric_tensor(self, q: torch.Tensor) -> torch.Tensor:
        G: torch.Tensor | None = None
        with shared_kinematics():  # the terms share one forward-kinematics pass
            for group in self.groups():
                term = group[0]
                G_group = term.metric_tensor(q) if len(group) == 1 else type(term).summed_metric_tensor(group, q)
                G = G_group if G is None else G + G_group
        if G is None:
            raise MetricError("a SumMetric needs at least one term.")
        return G

    def __repr__(self) -> str:
        return " + ".join(repr(t) for t in self.terms)


class EuclideanMetric(Metric):
    """G(q) = s I (the flat metric used in the paper's figures with M = I)."""

    def __init__(self, dof: int, scale: float = 1.0):
        if scale <= 0:
            raise MetricError(f"EuclideanMetric scale must be > 0, got {scale}.")
        self.dof = dof
        self.scale = scale

    def metric_tensor(self, q: torch.Tensor) -> torch.Tensor:
        eye = torch.eye(self.dof, dtype=q.dtype, device=q.device)
        return (self.scale * eye).expand(q.shape[0], self.dof, self.dof) + 0.0 * q[:, :1, None]

    def __repr__(self) -> str:
        return f"EuclideanMetric(dof={self.dof}, scale={self.scale})"


class FunctionMetric(Metric):
    """A metric given by a callable ``q (B, d) -> G (B, d, d)``."""

    def __init__(self, dof: int, function: Callable[[torch.Tensor], torch.Tensor], name: str = "G"):
        self.dof = dof
        self.function = function
        self.name = name

    def metric_tensor(self, q: torch.Tensor) -> torch.Tensor:
        return self.function(q)

    def __repr__(self) -> str:
        return f"FunctionMetric({self.name})"
