"""Barrier functions b(d) of a distance d to a no-go region (paper Section IV-A).

A barrier is large near the region (d -> 0) and vanishes (or nearly vanishes) away from it. The
region-avoiding metrics are built from b evaluated at the distance d > 0 between the configuration
(or the robot's collision geometry) and the region: d is in metres for task-space regions and in
radians for joint limits. Every barrier gives ``b(d)`` (``__call__``), and its closed-form first and
second derivatives (``derivative``, ``second_derivative``); all are batched over any tensor shape,
follow the dtype and device of ``d`` and are twice differentiable with autograd.

Barriers
--------
=======================  ==================================  ==================================
class                    b(d), d > 0                         notes
=======================  ==================================  ==================================
``ExponentialBarrier``   sigma * exp(-d^2 / lam^2)           soft: finite (b(0) = sigma)
``LogarithmicBarrier``   -sigma * log(d)                     strict; NEGATIVE for d > 1
``InverseBarrier``       sigma / d                           strict; the paper's (sigma = 1)
``InversePowerBarrier``  sigma / d^n                         strict
``CompactBarrier``       sigma * (1 - d/d0)^3 / d^n, d < d0  strict; 0 for d >= d0 (n = 1)
=======================  ==================================  ==================================

*Strict* barriers tend to +infinity as d -> 0+; only they can give strict region avoidance (paper,
Section IV-A). Strictness comes in two strengths (see ``docs/method.md``, 2.1): the metric length of a
path running into the region, the integral of sqrt(b(d)) dd from 0, is FINITE for the logarithmic
barrier and for 1/d (a geodesic can touch the boundary, then has to turn back) and INFINITE for
1/d^n with n >= 2 (the boundary is infinitely far away). ``length_diverges_at_boundary`` says which.

The logarithmic barrier (used as-is, as in the paper) is negative for d > 1 (in the units of d), so
a 1-D metric m + b(d) becomes zero at d = exp(m / sigma) and indefinite beyond it: the metric is
only usable on a bounded band around the region, and its value depends on the unit of d (metres
versus millimetres shift b by a constant). The geodesic acceleration it produces blows up where
m + b(d) = 0, which is what the paper notes after Eq. (10).

The compact barrier
-------------------
``CompactBarrier(sigma, d0, n)`` is b(d) = sigma * (1 - d/d0)^3 / d^n for 0 < d < d0 and exactly 0
for d >= d0. The factor (1 - d/d0)^3 makes b, b' and b'' all vanish at d0, so the barrier is C2
across d0 (its third derivative jumps there); it is positive, decreasing and convex on (0, d0) and
behaves like sigma / d^n as d -> 0+ (the (1 - d/d0)^3 factor tends to 1), so it keeps the
strictness of the inverse power barrier with the same sigma and n while having no influence at all
beyond the influence distance d0. The default n = 1 gives it the inverse barrier's behaviour near a
region (finite boundary length); n = 2 makes the boundary infinitely far but the energy far stiffer,
and the solver then ends in much worse minima (docs/decisions.md). Closed forms, with u = 1 - d/d0:

    b'(d)  = -sigma * u^2 * (3 d / d0 + n u) / d^(n+1)
    b''(d) =  sigma * (6 u / (d0^2 d^n) + 6 n u^2 / (d0 d^(n+1)) + n (n+1) u^3 / d^(n+2))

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
from dataclasses import MISSING, dataclass, field, fields
from typing import ClassVar

import torch

from geodesic_transfer.errors import MetricError

__all__ = [
    "BARRIER_KINDS",
    "Barrier",
    "CompactBarrier",
    "ExponentialBarrier",
    "InverseBarrier",
    "InversePowerBarrier",
    "LogarithmicBarrier",
    "StrictBarrier",
    "geodesic_acceleration_1d",
    "make_barrier",
]

#: Default floor of the extension, relative to the barrier's length scale.
DEFAULT_RELATIVE_FLOOR = 1e-6


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def _positive_float(cls_name: str, name: str, value: object) -> float:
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


def _positive_int(cls_name: str, name: str, value: object) -> int:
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


def _as_float_tensor(d: object, what: str = "d") -> torch.Tensor:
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
        d = _as_float_tensor(d)
        return self._b(d)

    def derivative(self, d: torch.Tensor) -> torch.Tensor:
        """Closed-form b'(d), elementwise (strict barriers: -inf for d <= 0)."""
        d = _as_float_tensor(d)
        return self._db(d)

    def second_derivative(self, d: torch.Tensor) -> torch.Tensor:
        """Closed-form b''(d), elementwise (strict barriers: +inf for d <= 0)."""
        d = _as_float_tensor(d)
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
            object.__setattr__(self, "floor", _positive_float(type(self).__name__, "floor", self.floor))

    @property
    def d_floor(self) -> float:
        """The floor f of the extension used when ``d_min`` is not given."""
        if self.floor is not None:
            return self.floor
        return DEFAULT_RELATIVE_FLOOR * self.length_scale

    # -- exact -------------------------------------------------------------------------------
    def _exact(self, fn, d: torch.Tensor, inside: float) -> torch.Tensor:
        d = _as_float_tensor(d)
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
        return _positive_float(type(self).__name__, "d_min", d_min)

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
        d = _as_float_tensor(d)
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


# --------------------------------------------------------------------------------------------
# concrete barriers
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ExponentialBarrier(Barrier):
    """b(d) = sigma * exp(-d^2 / lam^2): soft (b(0) = sigma is finite), symmetric in d."""

    sigma: float
    lam: float

    name: ClassVar[str] = "exp"

    def __post_init__(self) -> None:
        sigma = _positive_float("ExponentialBarrier", "sigma", self.sigma)
        object.__setattr__(self, "sigma", sigma)
        object.__setattr__(self, "lam", _positive_float("ExponentialBarrier", "lam", self.lam))

    @property
    def length_scale(self) -> float:
        return self.lam

    def _b(self, d):
        return self.sigma * torch.exp(-((d / self.lam) ** 2))

    def _db(self, d):
        lam2 = self.lam**2
        return -2.0 * self.sigma * d / lam2 * torch.exp(-(d**2) / lam2)

    def _ddb(self, d):
        lam2 = self.lam**2
        return self.sigma * (4.0 * d**2 / lam2**2 - 2.0 / lam2) * torch.exp(-(d**2) / lam2)


@dataclass(frozen=True)
class LogarithmicBarrier(StrictBarrier):
    """b(d) = -sigma * log(d). Strict, finite length to the boundary; NEGATIVE for d > 1."""

    sigma: float

    name: ClassVar[str] = "log"

    def __post_init__(self) -> None:
        sigma = _positive_float("LogarithmicBarrier", "sigma", self.sigma)
        object.__setattr__(self, "sigma", sigma)
        super().__post_init__()

    def _b(self, d):
        return -self.sigma * torch.log(d)

    def _db(self, d):
        return -self.sigma / d

    def _ddb(self, d):
        return self.sigma / d**2


@dataclass(frozen=True)
class InverseBarrier(StrictBarrier):
    """b(d) = sigma / d. Strict; the metric length to the boundary is finite (2 sqrt(sigma d))."""

    sigma: float

    name: ClassVar[str] = "inv"

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma", _positive_float("InverseBarrier", "sigma", self.sigma))
        super().__post_init__()

    def _b(self, d):
        return self.sigma / d

    def _db(self, d):
        return -self.sigma / d**2

    def _ddb(self, d):
        return 2.0 * self.sigma / d**3


@dataclass(frozen=True)
class InversePowerBarrier(StrictBarrier):
    """b(d) = sigma / d^n, n >= 1. Strict; infinite length to the boundary for n >= 2."""

    sigma: float
    n: int

    name: ClassVar[str] = "inv_pow"

    def __post_init__(self) -> None:
        sigma = _positive_float("InversePowerBarrier", "sigma", self.sigma)
        object.__setattr__(self, "sigma", sigma)
        object.__setattr__(self, "n", _positive_int("InversePowerBarrier", "n", self.n))
        super().__post_init__()

    @property
    def length_diverges_at_boundary(self) -> bool:
        return self.n >= 2

    def _b(self, d):
        return self.sigma * d.pow(-self.n)

    def _db(self, d):
        return -self.n * self.sigma * d.pow(-(self.n + 1))

    def _ddb(self, d):
        return self.n * (self.n + 1) * self.sigma * d.pow(-(self.n + 2))


@dataclass(frozen=True)
class CompactBarrier(StrictBarrier):
    """b(d) = sigma (1 - d/d0)^3 / d^n on (0, d0), exactly 0 for d >= d0; C2 at d0.

    Near d = 0 it behaves like sigma / d^n (strict; infinite boundary length for n >= 2). The
    default n = 1 keeps the solver out of the far worse minima of n = 2 (module docstring).
    """

    sigma: float
    d0: float
    n: int = 1

    name: ClassVar[str] = "compact"

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma", _positive_float("CompactBarrier", "sigma", self.sigma))
        object.__setattr__(self, "d0", _positive_float("CompactBarrier", "d0", self.d0))
        object.__setattr__(self, "n", _positive_int("CompactBarrier", "n", self.n))
        super().__post_init__()
        if self.floor is not None and self.floor >= self.d0:
            raise MetricError(
                f"CompactBarrier: parameter 'floor'={self.floor:g} must be smaller than the "
                f"influence distance d0={self.d0:g}; choose e.g. floor={1e-6 * self.d0:g}."
            )

    @property
    def length_scale(self) -> float:
        return self.d0

    @property
    def support(self) -> float:
        return self.d0

    @property
    def length_diverges_at_boundary(self) -> bool:
        return self.n >= 2

    def _u(self, d):
        # clamp: exactly zero (with zero gradient) beyond the influence distance d0
        return torch.clamp(1.0 - d / self.d0, min=0.0)

    def _b(self, d):
        u = self._u(d)
        return self.sigma * u**3 * d.pow(-self.n)

    def _db(self, d):
        u = self._u(d)
        n = self.n
        return -self.sigma * u**2 * (3.0 * d / self.d0 + n * u) * d.pow(-(n + 1))

    def _ddb(self, d):
        u = self._u(d)
        n, d0 = self.n, self.d0
        return self.sigma * (
            6.0 * u / d0**2 * d.pow(-n) + 6.0 * n * u**2 / d0 * d.pow(-(n + 1)) + n * (n + 1) * u**3 * d.pow(-(n + 2))
        )


# --------------------------------------------------------------------------------------------
# factory
# --------------------------------------------------------------------------------------------

BARRIER_KINDS: dict[str, type[Barrier]] = {
    "exp": ExponentialBarrier,
    "log": LogarithmicBarrier,
    "inv": InverseBarrier,
    "inv_pow": InversePowerBarrier,
    "compact": CompactBarrier,
}

_ALIASES = {"lambda": "lam"}


def make_barrier(kind: str, **params: object) -> Barrier:
    """Build a barrier by kind: 'exp' (sigma, lam), 'log' (sigma), 'inv' (sigma),
    'inv_pow' (sigma, n), 'compact' (sigma, d0, n=1); strict kinds also take ``floor``.

    ``lambda`` is accepted as an alias of ``lam`` (for configuration files).
    """
    if not isinstance(kind, str) or kind not in BARRIER_KINDS:
        raise MetricError(
            f"unknown barrier kind {kind!r}; valid kinds are "
            f"{', '.join(repr(k) for k in BARRIER_KINDS)}; pick one of them."
        )
    cls = BARRIER_KINDS[kind]
    for alias, target in _ALIASES.items():
        if alias in params:
            if target in params:
                raise MetricError(
                    f"barrier {kind!r}: both '{alias}' and '{target}' were given; "
                    f"'{alias}' is an alias of '{target}', give only one."
                )
            params[target] = params.pop(alias)
    allowed = [f.name for f in fields(cls)]
    required = [f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING]
    for key in params:
        if key not in allowed:
            raise MetricError(
                f"barrier {kind!r} got an unknown parameter '{key}'; its parameters are "
                f"{', '.join(allowed)} (required: {', '.join(required)}); remove or rename it."
            )
    missing = [k for k in required if k not in params]
    if missing:
        raise MetricError(
            f"barrier {kind!r} is missing required parameter(s) {', '.join(missing)}; "
            f"its parameters are {', '.join(allowed)}; add e.g. {missing[0]}: {1 if missing[0] == 'n' else 1.0}."
        )
    return cls(**params)


# --------------------------------------------------------------------------------------------
# 1-D geodesic acceleration (paper Eq. (9))
# --------------------------------------------------------------------------------------------


def geodesic_acceleration_1d(
    barrier: Barrier,
    q: torch.Tensor,
    qd: torch.Tensor,
    m: float | torch.Tensor = 1.0,
    *,
    clamped: bool = False,
) -> torch.Tensor:
    """qdd = -Gamma qd^2 with Gamma = 1/2 b'(q) / (m + b(q)) (paper Eq. (9), region at q_a = 0).

    ``q`` is the distance to the region (d = q); ``m`` the constant 1-D metric (the paper uses
    m = 1). Tensors broadcast. With ``clamped=False`` (default) a strict barrier needs q > 0 and the
    exact barrier is used; ``clamped=True`` uses the floor extension (finite for every q).

    Exact results for m = 1 (the paper's printed forms, checked in the tests):
    exp: q / ((lam^2/sigma) exp(q^2/lam^2) + lam^2) qd^2 (as printed); log: sigma /
    (2 (q - sigma q log q)) qd^2 (as printed); inv: sigma / (2 q (q + sigma)) qd^2, whose limit
    for q -> 0 (or sigma -> inf) is the printed qd^2 / (2 q).
    """
    if not isinstance(barrier, Barrier):
        raise MetricError(
            f"geodesic_acceleration_1d: 'barrier' must be a Barrier, got {type(barrier).__name__}; "
            "build one with make_barrier(kind, ...)."
        )
    q = _as_float_tensor(q, "q")
    qd = _as_float_tensor(qd, "qd")
    if isinstance(m, torch.Tensor):
        m_val: float | torch.Tensor = m
    else:
        m_val = _positive_float("geodesic_acceleration_1d", "m", m)
    if clamped:
        b, db = barrier.evaluate_clamped(q), barrier.derivative_clamped(q)
    else:
        if barrier.is_strict and bool((q <= 0).any()):
            raise MetricError(
                f"geodesic_acceleration_1d: the {barrier.name!r} barrier is only defined for "
                f"q > 0, got min(q) = {float(q.min()):g}; pass q > 0, or clamped=True to use "
                "the floor extension inside the region."
            )
        b, db = barrier(q), barrier.derivative(q)
    return -0.5 * db / (m_val + b) * qd**2
