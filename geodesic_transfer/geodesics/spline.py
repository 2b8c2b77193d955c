"""Cubic splines with fixed end points: the curve family of the geodesic solver (paper Section V).

A curve zeta(t), t in [0, 1], in R^d is the cubic spline that INTERPOLATES the K + 2 knot values
(q_i, c_1, ..., c_K, q_f) at the uniform knot times t_j = j / (K + 1), j = 0, ..., K + 1. The end
points q_i, q_f are fixed; the K interior knot values c_k are the free "control points" that the
solver optimises. Everything is batched over B independent problems: q_i, q_f have shape (B, d) and
the control points shape (B, K, d).

Linearity
---------
An interpolating spline depends linearly on its knot values, so for sample times t (N,)

    zeta(t) = A0(t) @ knots,   zeta'(t) = A1(t) @ knots,   zeta''(t) = A2(t) @ knots,

with ``knots`` (B, K+2, d) and basis matrices A0, A1, A2 (N, K+2) that depend only on K and t.
``spline_basis`` builds them in float64 (solve once per K for the knot moments, then evaluate the
piecewise cubic), and ``CubicSpline`` caches them per (K, t, dtype, device), so evaluating a batch
of curves is one matmul and is differentiable with respect to the control points. Derivatives are
with respect to the curve parameter t in [0, 1] (not the knot index).

End condition: not-a-knot
-------------------------
Two extra conditions close the interpolation problem. We use NOT-A-KNOT (the third derivative is
continuous at t_1 and t_K, i.e. the first two and the last two pieces are single cubics), because

* it adds no artificial condition on the curve itself: a geodesic generally accelerates at its end
  points (zeta'' = -Gamma(zeta)(zeta', zeta') != 0), which the natural spline (zeta'' = 0 at both
  ends) forbids, biasing the end segments and giving only O(h^2) accuracy there; a clamped spline
  needs the end velocities, which are exactly the unknowns of the boundary-value problem;
* it reproduces every cubic polynomial exactly (for K >= 2) and is O(h^4) accurate everywhere, so a
  smooth geodesic is represented with the fewest control points.

With K = 1 (three knots) not-a-knot degenerates: the spline is the single parabola through the
three knots (as in scipy's ``CubicSpline(bc_type='not-a-knot')``); it reproduces quadratics. With
K = 2 it is the single cubic through the four knots. Any K reproduces straight lines: the
straight-line initial guess of ``CubicSpline.from_endpoints`` (control points equally spaced on the
segment) is the line q_i + t (q_f - q_i), with constant velocity q_f - q_i and zero acceleration.

Errors are ``SolverError`` with what was wrong, what is allowed and how to fix it.
"""

from __future__ import annotations

import functools
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import torch

from geodesic_transfer.errors import SolverError

__all__ = ["CubicSpline", "knot_times", "spline_basis"]


# --------------------------------------------------------------------------------------------
# basis
# --------------------------------------------------------------------------------------------


def _check_num_control_points(num_control_points: object) -> int:
    if isinstance(num_control_points, bool) or not isinstance(num_control_points, numbers.Integral):
        raise SolverError(
            f"the number of control points K must be an integer >= 1, got {num_control_points!r} "
            f"of type {type(num_control_points).__name__}; pass e.g. num_control_points=8."
        )
    k = int(num_control_points)
    if k < 1:
        raise SolverError(
            f"the number of control points K must be >= 1, got {k}; a spline with fixed end points "
            "needs at least one free interior knot; pass e.g. num_control_points=8."
        )
    return k


def _check_times(t: object) -> torch.Tensor:
    """Sample times as a float64 CPU tensor of shape (N,), finite, inside [0, 1]."""
    if isinstance(t, torch.Tensor):
        if t.is_complex() or t.dtype == torch.bool:
            raise SolverError(f"sample times t must be real, got dtype {t.dtype}; pass a float tensor in [0, 1].")
        t64 = t.detach().to(device="cpu", dtype=torch.float64)
    else:
        try:
            t64 = torch.as_tensor(t, dtype=torch.float64)
        except (TypeError, ValueError, RuntimeError) as exc:
            raise SolverError(
                f"sample times t must be a 1-D tensor or sequence of floats, got "
                f"{type(t).__name__}; pass e.g. torch.linspace(0, 1, 64)."
            ) from exc
    if t64.ndim != 1:
        raise SolverError(
            f"sample times t must have shape (N,), got shape {tuple(t64.shape)}; pass a 1-D tensor "
            "(for one time use torch.tensor([t]))."
        )
    if t64.numel() and not bool(torch.isfinite(t64).all()):
        raise SolverError("sample times t contain NaN or inf; pass finite times in [0, 1].")
    if t64.numel() and (float(t64.min()) < 0.0 or float(t64.max()) > 1.0):
        raise SolverError(
            f"sample times t must lie in [0, 1], got range [{float(t64.min()):g}, "
            f"{float(t64.max()):g}]; the spline is only defined between its end points (t=0: q_i, "
            "t=1: q_f), rescale or clamp the times."
        )
    return t64


@functools.lru_cache(maxsize=64)
def _moment_matrix(num_control_points: int) -> torch.Tensor:
    """Q (n, n), n = K + 2, float64: the knot second derivatives (moments) are M = Q @ knots.

    Uniform spacing h = 1 / (K + 1). Interior rows: M_{j-1} + 4 M_j + M_{j+1}
    = 6 / h^2 (P_{j-1} - 2 P_j + P_{j+1}); not-a-knot rows: M_0 - 2 M_1 + M_2 = 0 and
    M_{n-3} - 2 M_{n-2} + M_{n-1} = 0 (continuous third derivative at t_1 and t_{n-2}).
    For K = 1 (n = 3) both conditions coincide: the parabola, with constant moment
    (P_0 - 2 P_1 + P_2) / h^2.
    """
    k = num_control_points
    n = k + 2
    h = 1.0 / (k + 1)
    second_difference = torch.tensor([1.0, -2.0, 1.0], dtype=torch.float64)
    if n == 3:
        return (second_difference / h**2).expand(3, 3).clone()
    lhs = torch.zeros(n, n, dtype=torch.float64)
    rhs = torch.zeros(n, n, dtype=torch.float64)
    lhs[0, 0:3] = second_difference
    lhs[n - 1, n - 3 : n] = second_difference
    for j in range(1, n - 1):
        lhs[j, j - 1 : j + 2] = torch.tensor([1.0, 4.0, 1.0], dtype=torch.float64)
        rhs[j, j - 1 : j + 2] = 6.0 / h**2 * second_difference
    return torch.linalg.solve(lhs, rhs)


def _basis_float64(k: int, t64: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    n = k + 2
    segments = n - 1
    h = 1.0 / segments
    q = _moment_matrix(k)
    scaled = t64 * segments
    j = torch.clamp(torch.floor(scaled), 0, segments - 1).to(torch.long)
    # local coordinate in [0, 1]; exact at t = 0 and t = 1 (integers times integers)
    s = (scaled - j.to(torch.float64)).unsqueeze(-1)
    r = 1.0 - s
    eye = torch.eye(n, dtype=torch.float64)
    e0, e1 = eye[j], eye[j + 1]
    q0, q1 = q[j], q[j + 1]
    a0 = r * e0 + s * e1 + (h**2 / 6.0) * ((r**3 - r) * q0 + (s**3 - s) * q1)
    a1 = (e1 - e0) / h + (h / 6.0) * ((1.0 - 3.0 * r**2) * q0 + (3.0 * s**2 - 1.0) * q1)
    a2 = r * q0 + s * q1
    return a0, a1, a2


def spline_basis(
    num_control_points: int,
    t: torch.Tensor | Sequence[float],
    *,
    dtype: torch.dtype = torch.float64,
    device: torch.device | str | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Basis matrices (A0, A1, A2), each (N, K+2), of the not-a-knot spline with K control points.

    For knots (B, K+2, d) = (q_i, c_1..c_K, q_f): positions = A0 @ knots, velocities = A1 @ knots,
    accelerations = A2 @ knots (derivatives with respect to t in [0, 1]). Built in float64, then
    cast to ``dtype`` / ``device``. Rows of A0 sum to 1 and rows of A1, A2 to 0.
    """
    k = _check_num_control_points(num_control_points)
    t64 = _check_times(t)
    a0, a1, a2 = (a.to(dtype=dtype, device=device) for a in _basis_float64(k, t64))
    return a0, a1, a2


def knot_times(num_control_points: int, *, dtype: torch.dtype = torch.float64, device=None) -> torch.Tensor:
    """The K + 2 uniform knot times t_j = j / (K + 1), j = 0..K+1."""
    k = _check_num_control_points(num_control_points)
    return torch.arange(k + 2, dtype=torch.float64).div(k + 1).to(dtype=dtype, device=device)


@functools.lru_cache(maxsize=32)
def _cached_basis(k: int, t_bytes: bytes, num: int, dtype: torch.dtype, device: str):
    t64 = torch.frombuffer(bytearray(t_bytes), dtype=torch.float64) if num else torch.zeros(0)
    t64 = t64.to(torch.float64)
    return tuple(a.to(dtype=dtype, device=device) for a in _basis_float64(k, t64))


# --------------------------------------------------------------------------------------------
# curve
# --------------------------------------------------------------------------------------------


def _check_tensor(name: str, x: object, ndim: int, shape_text: str) -> torch.Tensor:
    if not isinstance(x, torch.Tensor):
        raise SolverError(
            f"{name} must be a torch tensor of shape {shape_text}, got {type(x).__name__}; "
            "convert it with torch.as_tensor(..., dtype=torch.float64)."
        )
    if not x.is_floating_point():
        raise SolverError(
            f"{name} must be a floating tensor (float32 or float64), got dtype {x.dtype}; convert it with .double()."
        )
    if x.ndim != ndim:
        raise SolverError(
            f"{name} must have shape {shape_text}, got shape {tuple(x.shape)}"
            + ("; add a batch dimension with x[None]." if x.ndim == ndim - 1 else ".")
        )
    if not bool(torch.isfinite(x.detach()).all()):
        raise SolverError(f"{name} contains NaN or inf; pass finite joint values.")
    return x


@dataclass(frozen=True, eq=False)
class CubicSpline:
    """Batched not-a-knot cubic spline through (q_i, c_1, ..., c_K, q_f) at t_j = j / (K + 1).

    Fields: ``q_i``, ``q_f`` (B, d) fixed end points; ``control_points`` (B, K, d) free interior
    knot values (may require grad). All three share dtype and device, which the outputs follow.
    Evaluation: ``positions(t)``, ``velocities(t)``, ``accelerations(t)`` for t (N,) in [0, 1]
    give (B, N, d); ``evaluate(t)`` gives all three. Immutable: ``with_control_points`` returns a
    new curve with the same end points.
    """

    q_i: torch.Tensor
    q_f: torch.Tensor
    control_points: torch.Tensor

    def __post_init__(self) -> None:
        q_i = _check_tensor("q_i", self.q_i, 2, "(B, d)")
        q_f = _check_tensor("q_f", self.q_f, 2, "(B, d)")
        c = _check_tensor("control_points", self.control_points, 3, "(B, K, d)")
        if q_i.shape != q_f.shape:
            raise SolverError(
                f"q_i and q_f must have the same shape (B, d), got {tuple(q_i.shape)} and "
                f"{tuple(q_f.shape)}; pass one start and one goal per problem."
            )
        b, d = q_i.shape
        if b < 1 or d < 1:
            raise SolverError(f"q_i must have shape (B, d) with B >= 1 and d >= 1, got {tuple(q_i.shape)}.")
        if c.shape[0] != b or c.shape[2] != d or c.shape[1] < 1:
            raise SolverError(
                f"control_points must have shape (B, K, d) = ({b}, K, {d}) with K >= 1 to match "
                f"q_i {tuple(q_i.shape)}, got {tuple(c.shape)}; build them with "
                "CubicSpline.from_endpoints(q_i, q_f, K)."
            )
        if not (q_i.dtype == q_f.dtype == c.dtype):
            raise SolverError(
                f"q_i, q_f and control_points must share one dtype, got {q_i.dtype}, {q_f.dtype} "
                f"and {c.dtype}; cast them with .to(dtype)."
            )
        if not (q_i.device == q_f.device == c.device):
            raise SolverError(
                f"q_i, q_f and control_points must be on one device, got {q_i.device}, "
                f"{q_f.device} and {c.device}; move them with .to(device)."
            )

    # -- construction ------------------------------------------------------------------------
    @classmethod
    def from_endpoints(cls, q_i: torch.Tensor, q_f: torch.Tensor, num_control_points: int) -> CubicSpline:
        """The straight line q_i + t (q_f - q_i): control points on the segment at knot times."""
        k = _check_num_control_points(num_control_points)
        q_i = _check_tensor("q_i", q_i, 2, "(B, d)")
        q_f = _check_tensor("q_f", q_f, 2, "(B, d)")
        if q_i.shape != q_f.shape:
            raise SolverError(
                f"q_i and q_f must have the same shape (B, d), got {tuple(q_i.shape)} and "
                f"{tuple(q_f.shape)}; pass one start and one goal per problem."
            )
        if q_i.dtype != q_f.dtype or q_i.device != q_f.device:
            raise SolverError(
                f"q_i and q_f must share dtype and device, got {q_i.dtype}/{q_i.device} and "
                f"{q_f.dtype}/{q_f.device}; cast them with .to(...)."
            )
        tj = knot_times(k, dtype=q_i.dtype, device=q_i.device)[1:-1]  # (K,)
        c = q_i.detach().unsqueeze(1) + tj[None, :, None] * (q_f - q_i).detach().unsqueeze(1)
        return cls(q_i, q_f, c)

    def with_control_points(self, control_points: torch.Tensor) -> CubicSpline:
        """A new spline with the same end points and the given control points (B, K, d)."""
        return CubicSpline(self.q_i, self.q_f, control_points)

    def problem(self, b: int) -> CubicSpline:
        """Problem ``b`` of the batch as a batch of one (negative ``b`` counts from the end)."""
        B = self.batch_size
        if not isinstance(b, numbers.Integral) or not -B <= b < B:
            raise SolverError(f"problem index {b!r} is out of range for a batch of {B} (0 ... {B - 1}).")
        b = int(b) % B
        return CubicSpline(self.q_i[b : b + 1], self.q_f[b : b + 1], self.control_points[b : b + 1])

    # -- properties --------------------------------------------------------------------------
    @property
    def num_control_points(self) -> int:
        return self.control_points.shape[1]

    @property
    def batch_size(self) -> int:
        return self.q_i.shape[0]

    @property
    def dim(self) -> int:
        return self.q_i.shape[1]

    @property
    def dtype(self) -> torch.dtype:
        return self.q_i.dtype

    @property
    def device(self) -> torch.device:
        return self.q_i.device

    @property
    def knots(self) -> torch.Tensor:
        """(B, K+2, d): q_i, the control points, q_f."""
        return torch.cat([self.q_i.unsqueeze(1), self.control_points, self.q_f.unsqueeze(1)], 1)

    @property
    def knot_times(self) -> torch.Tensor:
        """(K+2,) uniform knot times j / (K + 1), in the spline's dtype and device."""
        return knot_times(self.num_control_points, dtype=self.dtype, device=self.device)

    # -- evaluation --------------------------------------------------------------------------
    def basis(self, t: torch.Tensor | Sequence[float]):
        """Cached (A0, A1, A2), each (N, K+2), in this spline's dtype and device.

        The tensors are shared by every call with the same (K, t, dtype, device): do not modify
        them in place.
        """
        t64 = _check_times(t).contiguous()
        return _cached_basis(
            self.num_control_points,
            t64.numpy().tobytes(),
            t64.numel(),
            self.dtype,
            str(self.device),
        )

    def positions(self, t: torch.Tensor | Sequence[float]) -> torch.Tensor:
        """zeta(t): (B, N, d)."""
        return torch.matmul(self.basis(t)[0], self.knots)

    def velocities(self, t: torch.Tensor | Sequence[float]) -> torch.Tensor:
        """zeta'(t) = d zeta / dt: (B, N, d)."""
        return torch.matmul(self.basis(t)[1], self.knots)

    def accelerations(self, t: torch.Tensor | Sequence[float]) -> torch.Tensor:
        """zeta''(t) = d^2 zeta / dt^2: (B, N, d)."""
        return torch.matmul(self.basis(t)[2], self.knots)

    def evaluate(self, t: torch.Tensor | Sequence[float]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(positions, velocities, accelerations), each (B, N, d), from one basis look-up."""
        a0, a1, a2 = self.basis(t)
        knots = self.knots
        return torch.matmul(a0, knots), torch.matmul(a1, knots), torch.matmul(a2, knots)
