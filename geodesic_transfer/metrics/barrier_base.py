"""The barrier interface: b(d), its closed-form derivatives, and the floor extension below d = 0.

A barrier b(d) of a distance d to a no-go region (paper Section IV-A) gives ``b(d)``
(``__call__``) and its closed-form first and second derivatives (``derivative``,
``second_derivative``); all are batched over any tensor shape, follow the dtype and device of
``d`` and are twice differentiable with autograd. :class:`Barrier` is that interface (a soft
barrier, finite everywhere, implements it as it is); :class:`StrictBarrier` adds what every
barrier with b(d) -> +inf as d -> 0+ shares: exact limits for d <= 0 and the floor extension for
solvers. The barrier families and ``make_barrier`` are in :mod:`geodesic_transfer.metrics.barriers`.

Inside the region (d <= 0): exact values and the floor extension
-----------------------------------------------------------------
The barriers are only defined for d > 0, and the metric built from them is only a Riemannian metric
there (sigma / d turns negative for d < 0). Deliberately:

* ``__call__``, ``derivative`` and ``second_derivative`` of a strict barrier are EXACT: for d <= 0
  they return the limits from the right, b = +inf, b' = -inf, b'' = +inf (NaN stays NaN). Autograd
  through these entries gives a zero gradient (never NaN), so do not optimise with them; use them
  to check or certify.
* ``evaluate_clamped(d, d_min=None)`` (and ``derivative_clamped``, ``second_derivative_clamped``)
  continue a strict barrier below a small floor f = ``d_min`` (default ``d_floor``: the barrier's
  ``floor`` field, or 1e-6 times its length scale: 1 for log/inv/inv_pow, d0 for compact) by its
  second-order Taylor polynomial at f:

      b_ext(d) = b(f) + b'(f) (d - f) + 1/2 b''(f) (d - f)^2        for d < f,

  and equal b(d) for d >= f. Since b'(f) < 0 < b''(f), b_ext is finite, C2 at f, convex, and
  strictly decreasing for all d < f, so the energy gradient of a curve sample inside the region is
  huge, finite and points towards increasing d: a solver started from an infeasible initial guess
  (e.g. the straight line through the table) is pushed out. This extension is a numerical device
  for solvers only; certification must never trust it and must test d > 0 on the exact distances.
  With f = 1e-6 the coefficients are large (for sigma/d^n, b''(f) ~ n(n+1) sigma 1e6^(n+2)); if one
  of them overflows the working dtype a MetricError says to raise the floor or use float64. A
  larger floor (e.g. 1e-3) conditions gradient-based solvers better; it only changes the barrier
  on d < f.

The exponential barrier is finite everywhere; its ``evaluate_clamped`` equals ``__call__``. It is
evaluated as written for any d, i.e. it is symmetric, b(d) = b(|d|): with a signed distance this is
the paper's b(|v|), and inside the region it DEcreases with depth, so (as a soft barrier) it gives
no push out of a region once a curve is inside.
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass, field
from typing import ClassVar

import torch

from geodesic_transfer.errors import MetricError

__all__ = ["DEFAULT_RELATIVE_FLOOR", "Barrier", "StrictBarrier"]

#: Default floor of the extension, relative to the barrier's length scale.
DEFAULT_RELATIVE_FLOOR = 1e-6


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def positive_float(cls_name: str, name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise MetricError(
            f"{cls_name}: parameter '{name}' must be a positive real number, got "
            f"{value!r} of type {type(value).__name__}; pass a float such as {name}=1.0."
        )
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise MetricError(
            f"{cls_name}: parameter '{name}' must be finite and > 0, got {v!r}; "
            f"choose a positive value such as {name}=1.0."
        )
    return v


def positive_int(cls_name: str, name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise MetricError(
            f"{cls_name}: parameter '{name}' must be an integer >= 1, got {value!r} of type "
            f"{type(value).__name__}; pass an int such as {name}=2."
        )
    v = int(value)
    if v < 1:
        raise MetricError(
            f"{cls_name}: parameter '{name}' must be an integer >= 1, got {v}; "
            f"use {name}=1 (1/d) or {name}=2 (1/d^2, infinite length to the boundary)."
        )
    return v


def as_float_tensor(d: object, what: str = "d") -> torch.Tensor:
    if isinstance(d, torch.Tensor):
        if d.is_floating_point():
            return d
        if d.is_complex():
            raise MetricError(
                f"barrier input '{what}' must be a real floating tensor, got dtype {d.dtype}; pass real distances."
            )
        return d.to(torch.get_default_dtype())
    try:
        return torch.as_tensor(d, dtype=torch.float64)
    except (TypeError, ValueError, RuntimeError) as exc:
        raise MetricError(
            f"barrier input '{what}' must be a tensor or a number, got {type(d).__name__}; "
            "pass distances as a torch tensor."
        ) from exc


# --------------------------------------------------------------------------------------------
# base classes
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Barrier:
    """A barrier function b(d) of a distance d; see the module docstring.

    Subclasses implement ``_b``, ``_db`` and ``_ddb`` (value, first and second derivative), written
    with differentiable torch operations so that autograd through ``__call__`` is exact to second
    order and can be checked against the closed forms.
    """

    #: Short identifier used by ``make_barrier``.
    name: ClassVar[str] = "barrier"
    #: True when b(d) -> +inf as d -> 0+ (strict region avoidance).
    is_strict: ClassVar[bool] = False

    # -- hooks -----------------------------------------------------------------------------
    def _b(self, d: torch.Tensor) -> torch.Tensor:  # pragma: no cover - abstract
        raise NotImplementedError

    def _db(self, d: torch.Tensor) -> torch.Tensor:  # pragma: no cover - abstract
        raise NotImplementedError

    def _ddb(self, d: torch.Tensor) -> torch.Tensor:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- properties ------------------------------------------------------------------------
    @property
    def length_scale(self) -> float:
        """Characteristic length of the barrier in the units of d (1 when it has none)."""
        return 1.0

    @property
    def length_diverges_at_boundary(self) -> bool:
        """Whether the metric length integral of sqrt(b) from d = 0 diverges (docs/method.md, 2.1)."""
        return False

    @property
    def support(self) -> float | None:
        """Distance from which on b(d), and so every derivative, is exactly zero (None: no
        such distance). Region terms need no geometry of regions at d >= support."""
        return None

    # -- exact evaluation ------------------------------------------------------------------
    def __call__(self, d: torch.Tensor) -> torch.Tensor:
        """b(d), elementwise; exact (strict barriers: +inf for d <= 0)."""
        d = as_float_tensor(d)
        return self._b(d)

    def derivative(self, d: torch.Tensor) -> torch.Tensor:
        """Closed-form b'(d), elementwise (strict barriers: -inf for d <= 0)."""
        d = as_float_tensor(d)
        return self._db(d)

    def second_derivative(self, d: torch.Tensor) -> torch.Tensor:
        """Closed-form b''(d), elementwise (strict barriers: +inf for d <= 0)."""
        d = as_float_tensor(d)
        return self._ddb(d)

    # -- solver-friendly evaluation -----------------------------------------------------------
    def evaluate_clamped(self, d: torch.Tensor, d_min: float | None = None) -> torch.Tensor:
        """b(d), finite everywhere (no extension needed for a soft barrier)."""
        return self(d)

    def derivative_clamped(self, d: torch.Tensor, d_min: float | None = None) -> torch.Tensor:
        """Derivative of ``evaluate_clamped``."""
        return self.derivative(d)

    def second_derivative_clamped(self, d: torch.Tensor, d_min: float | None = None) -> torch.Tensor:
        """Second derivative of ``evaluate_clamped``."""
        return self.second_derivative(d)


@dataclass(frozen=True)
class StrictBarrier(Barrier):
    """A barrier with b(d) -> +inf as d -> 0+, defined for d > 0 only.

    ``floor`` (keyword-only, units of d) is where ``evaluate_clamped`` switches to the quadratic
    Taylor extension; None means 1e-6 times ``length_scale``.
    """

    is_strict: ClassVar[bool] = True
    floor: float | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        if self.floor is not None:
            object.__setattr__(self, "floor", positive_float(type(self).__name__, "floor", self.floor))

    @property
    def d_floor(self) -> float:
        """The floor f of the extension used when ``d_min`` is not given."""
        if self.floor is not None:
            return self.floor
        return DEFAULT_RELATIVE_FLOOR * self.length_scale

    # -- exact -------------------------------------------------------------------------------
    def _exact(self, fn, d: torch.Tensor, inside: float) -> torch.Tensor:
        d = as_float_tensor(d)
        pos = d > 0
        # Evaluate the formula on a safe input so that the unused branch is finite and autograd
        # never meets inf * 0.
        d_safe = torch.where(pos, d, torch.ones_like(d))
        fill = torch.where(torch.isnan(d), d, torch.full_like(d, inside))
        return torch.where(pos, fn(d_safe), fill)

    def __call__(self, d: torch.Tensor) -> torch.Tensor:
        """Exact b(d): +inf for d <= 0 (zero autograd gradient there; see module docstring)."""
        return self._exact(self._b, d, math.inf)

    def derivative(self, d: torch.Tensor) -> torch.Tensor:
        """Exact closed-form b'(d): -inf for d <= 0 (the limit d -> 0+)."""
        return self._exact(self._db, d, -math.inf)

    def second_derivative(self, d: torch.Tensor) -> torch.Tensor:
        """Exact closed-form b''(d): +inf for d <= 0 (the limit d -> 0+)."""
        return self._exact(self._ddb, d, math.inf)

    # -- extension ---------------------------------------------------------------------------
    def _resolve_floor(self, d_min: float | None) -> float:
        if d_min is None:
            return self.d_floor
        return positive_float(type(self).__name__, "d_min", d_min)

    def taylor_coefficients(
        self, d_min: float | None = None, dtype: torch.dtype = torch.float64
    ) -> tuple[float, float, float]:
        """(b(f), b'(f), b''(f)) at the floor f, computed in float64, checked to fit ``dtype``
        (memoised per barrier, floor and dtype: the same floats without a dozen scalar
        operations per evaluation)."""
        return _taylor_coefficients(self, self._resolve_floor(d_min), dtype)

    def _taylor_coefficients(self, f: float, dtype: torch.dtype) -> tuple[float, float, float]:
        ft = torch.tensor(f, dtype=torch.float64)
        coeffs = (float(self._b(ft)), float(self._db(ft)), float(self._ddb(ft)))
        limit = torch.finfo(dtype).max
        if not all(math.isfinite(c) and abs(c) < limit for c in coeffs):
            raise MetricError(
                f"{type(self).__name__}: the extension below the floor f={f:g} has Taylor "
                f"coefficients (b, b', b'') = {coeffs} that overflow {dtype}; raise the floor "
                f"(floor=... or d_min=..., e.g. 1e-3) or evaluate in float64."
            )
        if not coeffs[1] < 0.0 < coeffs[2]:
            raise MetricError(
                f"{type(self).__name__}: the floor f={f:g} is outside the barrier's decreasing, "
                f"convex range (b'(f)={coeffs[1]:g}, b''(f)={coeffs[2]:g}); choose a floor "
                f"closer to 0 (below the influence distance)."
            )
        return coeffs

    def _split(self, d: torch.Tensor, d_min: float | None):
        d = as_float_tensor(d)
        f = self._resolve_floor(d_min)
        b0, b1, b2 = self.taylor_coefficients(f, d.dtype)
        above = d >= f
        f_t = torch.full_like(d, f)
        d_hi = torch.where(above, d, f_t)  # >= f: the formula is finite and smooth there
        delta = torch.where(above, torch.zeros_like(d), d - f_t)  # <= 0 (or NaN)
        return above, d_hi, delta, (b0, b1, b2)

    def evaluate_clamped(self, d: torch.Tensor, d_min: float | None = None) -> torch.Tensor:
        """b(d) for d >= f, its quadratic Taylor extension at f below (finite, C2, convex)."""
        above, d_hi, delta, (b0, b1, b2) = self._split(d, d_min)
        ext = b0 + delta * (b1 + 0.5 * b2 * delta)
        return torch.where(above, self._b(d_hi), ext)

    def derivative_clamped(self, d: torch.Tensor, d_min: float | None = None) -> torch.Tensor:
        """Closed-form derivative of ``evaluate_clamped``: b'(f) + b''(f) (d - f) below f."""
        above, d_hi, delta, (_, b1, b2) = self._split(d, d_min)
        return torch.where(above, self._db(d_hi), b1 + b2 * delta)

    def second_derivative_clamped(self, d: torch.Tensor, d_min: float | None = None) -> torch.Tensor:
        """Closed-form second derivative of ``evaluate_clamped``: b''(f) below f."""
        above, d_hi, delta, (_, _, b2) = self._split(d, d_min)
        return torch.where(above, self._ddb(d_hi), b2 + 0.0 * delta)


@functools.lru_cache(maxsize=256)
def _taylor_coefficients(barrier: StrictBarrier, f: float, dtype: torch.dtype) -> tuple[float, float, float]:
    return barrier._taylor_coefficients(f, dtype)
