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
An influence distance ``d0`` makes it a metric at every distance: sigma * (d/d0 - 1 - log(d/d0))
on (0, d0), 0 beyond (``LogarithmicBarrier``'s docstring).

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

The interface every barrier implements, and the floor extension of the strict ones below d = 0,
are in :mod:`geodesic_transfer.metrics.barrier_base`.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, fields
from typing import ClassVar

import torch

from geodesic_transfer.errors import MetricError
from geodesic_transfer.metrics.barrier_base import Barrier, StrictBarrier, positive_float, positive_int

__all__ = [
    "BARRIER_KINDS",
    "CompactBarrier",
    "ExponentialBarrier",
    "InverseBarrier",
    "InversePowerBarrier",
    "LogarithmicBarrier",
    "make_barrier",
]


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
        sigma = positive_float("ExponentialBarrier", "sigma", self.sigma)
        object.__setattr__(self, "sigma", sigma)
        object.__setattr__(self, "lam", positive_float("ExponentialBarrier", "lam", self.lam))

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
    """b(d) = -sigma * log(d): strict, finite length to the boundary; NEGATIVE for d > 1.

    With an influence distance ``d0`` it becomes b(d) = sigma * (d/d0 - 1 - log(d/d0)) on
    (0, d0) and exactly 0 for d >= d0: the same -sigma * log(d) growth near the region (up to a
    constant), positive everywhere, and C1 at d0 (b(d0) = b'(d0) = 0), so the metric stays
    positive definite at every distance.
    """

    sigma: float
    d0: float | None = None

    name: ClassVar[str] = "log"

    def __post_init__(self) -> None:
        sigma = positive_float("LogarithmicBarrier", "sigma", self.sigma)
        object.__setattr__(self, "sigma", sigma)
        if self.d0 is not None:
            object.__setattr__(self, "d0", positive_float("LogarithmicBarrier", "d0", self.d0))
        super().__post_init__()

    @property
    def length_scale(self) -> float:
        return 1.0 if self.d0 is None else self.d0

    @property
    def support(self) -> float | None:
        return self.d0

    def _inside(self, d, value):
        # zero (with zero gradient) from the influence distance d0 on
        return value if self.d0 is None else torch.where(d < self.d0, value, torch.zeros_like(value))

    def _b(self, d):
        if self.d0 is None:
            return -self.sigma * torch.log(d)
        x = d / self.d0
        return self._inside(d, self.sigma * (x - 1.0 - torch.log(x)))

    def _db(self, d):
        if self.d0 is None:
            return -self.sigma / d
        return self._inside(d, self.sigma * (1.0 / self.d0 - 1.0 / d))

    def _ddb(self, d):
        return self._inside(d, self.sigma / d**2)


@dataclass(frozen=True)
class InverseBarrier(StrictBarrier):
    """b(d) = sigma / d. Strict; the metric length to the boundary is finite (2 sqrt(sigma d))."""

    sigma: float

    name: ClassVar[str] = "inv"

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma", positive_float("InverseBarrier", "sigma", self.sigma))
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
        sigma = positive_float("InversePowerBarrier", "sigma", self.sigma)
        object.__setattr__(self, "sigma", sigma)
        object.__setattr__(self, "n", positive_int("InversePowerBarrier", "n", self.n))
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
        object.__setattr__(self, "sigma", positive_float("CompactBarrier", "sigma", self.sigma))
        object.__setattr__(self, "d0", positive_float("CompactBarrier", "d0", self.d0))
        object.__setattr__(self, "n", positive_int("CompactBarrier", "n", self.n))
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
    """Build a barrier by kind: 'exp' (sigma, lam), 'log' (sigma, d0=None), 'inv' (sigma),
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
