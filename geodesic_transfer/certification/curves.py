"""Joint-space curves as piecewise cubics, with exact extrema and total variation.

A curve q(t), t in [t_0, t_P], is given on pieces [b_p, b_{p+1}] by

    q(t) = c0 + c1 s + c2 s^2 + c3 s^3,   s = t - b_p,

coefficients (P, 4, d) (rad, or m for a prismatic joint). Two sources:

* samples (t_i, q_i) of a trajectory file: piecewise-LINEAR interpolation (c2 = c3 = 0), what a
  controller that interpolates the given way points executes;
* the solver's not-a-knot :class:`~geodesic_transfer.geodesics.spline.CubicSpline`: the pieces
  between its knot times j / (K + 1), from the position, velocity and acceleration at each
  piece's start and the (constant) jerk of the piece.

On a piece each joint is monotone between the CRITICAL times: the piece ends and the roots of
q' = c1 + 2 c2 s + 3 c3 s^2 (a quadratic) inside the piece. So the exact extrema of a joint
over the curve are among its values at the critical times, and its total variation over
[u, v] is

    TV_j(u, v) = integral_u^v |q_j'(t)| dt = V_j(v) - V_j(u),
    V_j(t) = sum of |q_j(c_{i+1}) - q_j(c_i)| over the critical times c_i < t, plus |q_j(t) - q_j(c)|,

c the last critical time before t. Both are exact (to rounding) and cheap: one search per time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from geodesic_transfer.errors import ConfigurationError

F64 = torch.float64


def _quadratic_roots(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Real roots (n, 2) of a x^2 + b x + c = 0 per row (NaN where there is none); linear and
    constant rows are handled (a = 0)."""
    roots = np.full((len(a), 2), np.nan)
    quad = np.abs(a) > 1e-300
    disc = b * b - 4 * a * c
    ok = quad & (disc >= 0)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    # the numerically stable pair: q = -(b + sign(b) sqrt(disc)) / 2, roots q / a and c / q
    qv = -0.5 * (b + np.where(b >= 0, 1.0, -1.0) * sq)
    with np.errstate(divide="ignore", invalid="ignore"):
        roots[ok, 0] = (qv / a)[ok]
        r2 = np.where(np.abs(qv) > 1e-300, c / qv, qv / a)
        roots[ok, 1] = r2[ok]
        lin = ~quad & (np.abs(b) > 1e-300)
        roots[lin, 0] = (-c / b)[lin]
    return roots


@dataclass(frozen=True)
class PiecewiseCubic:
    """``breaks`` (P + 1,) increasing times; ``coefficients`` (P, 4, d) of (1, s, s^2, s^3)."""

    breaks: np.ndarray
    coefficients: np.ndarray

    @property
    def dim(self) -> int:
        return self.coefficients.shape[2]

    @property
    def span(self) -> tuple[float, float]:
        return float(self.breaks[0]), float(self.breaks[-1])

    @classmethod
    def from_samples(cls, times, q) -> PiecewiseCubic:
        """Piecewise-linear interpolation of samples q (M, d) at strictly increasing ``times`` (M,)."""
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        q = np.asarray(q, dtype=np.float64)
        if q.ndim != 2 or len(q) != len(t) or len(t) < 2:
            raise ConfigurationError(
                f"a trajectory needs M >= 2 samples: times (M,) and q (M, d); got times {t.shape} and q {q.shape}."
            )
        if not (np.isfinite(t).all() and np.isfinite(q).all()):
            raise ConfigurationError("the trajectory has non-finite times or joint values (NaN or inf).")
        dt = np.diff(t)
        if (dt <= 0).any():
            i = int(np.argmax(dt <= 0))
            raise ConfigurationError(
                f"times must increase strictly; sample {i + 1} (t = {t[i + 1]!r}) does not follow "
                f"sample {i} (t = {t[i]!r})."
            )
        coef = np.zeros((len(t) - 1, 4, q.shape[1]))
        coef[:, 0] = q[:-1]
        coef[:, 1] = np.diff(q, axis=0) / dt[:, None]
        return cls(t, coef)

    @classmethod
    def from_spline(cls, spline, problem: int = 0) -> PiecewiseCubic:
        """The pieces of problem ``problem`` of a CubicSpline (parameter t in [0, 1])."""
        with torch.no_grad():
            knots = spline.knot_times.to(F64)
            h = knots[1:] - knots[:-1]
            pos, vel, acc = (x[0].to(F64) for x in spline.problem(problem).evaluate(knots.to(spline.dtype)))
        c3 = (acc[1:] - acc[:-1]) / (6.0 * h[:, None])
        coef = torch.stack([pos[:-1], vel[:-1], 0.5 * acc[:-1], c3], 1)
        return cls(knots.numpy().copy(), coef.numpy().copy())

    # ------------------------------------------------------------------ evaluation
    def _piece(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = np.clip(np.searchsorted(self.breaks, t, side="right") - 1, 0, len(self.breaks) - 2)
        return p, t - self.breaks[p]

    def positions(self, t) -> np.ndarray:
        """q(t): (n, d) for times t (n,)."""
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        p, s = self._piece(t)
        c = self.coefficients[p]  # (n, 4, d)
        s = s[:, None]
        return c[:, 0] + s * (c[:, 1] + s * (c[:, 2] + s * c[:, 3]))

    def critical_times(self, joint: int) -> np.ndarray:
        """Sorted times where joint ``joint`` may turn: the breaks and q_j' = 0 inside pieces."""
        c = self.coefficients[:, :, joint]
        h = np.diff(self.breaks)
        roots = _quadratic_roots(3 * c[:, 3], 2 * c[:, 2], c[:, 1])
        inside = np.isfinite(roots) & (roots > 0) & (roots < h[:, None])
        t = (self.breaks[:-1, None] + roots)[inside]
        return np.unique(np.concatenate([self.breaks, t]))

    def _tables(self):
        if "_tv" not in self.__dict__:
            tables = []
            for j in range(self.dim):
                c = self.critical_times(j)
                v = self.positions(c)[:, j]
                tables.append((c, v, np.concatenate([[0.0], np.cumsum(np.abs(np.diff(v)))])))
            object.__setattr__(self, "_tv", tables)
        return self.__dict__["_tv"]

    def cumulative_variation(self, t) -> np.ndarray:
        """V(t) (n, d): the total variation of each joint from the start up to t (n,)."""
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        q = self.positions(t)
        out = np.empty((len(t), self.dim))
        for j, (c, v, cum) in enumerate(self._tables()):
            i = np.clip(np.searchsorted(c, t, side="right") - 1, 0, len(c) - 1)
            out[:, j] = cum[i] + np.abs(q[:, j] - v[i])
        return out

    def variation(self, t0, t1) -> np.ndarray:
        """TV_j(t0, t1) (n, d) = integral of |q_j'| over [t0, t1] (t0 <= t1, (n,) each)."""
        return np.maximum(self.cumulative_variation(t1) - self.cumulative_variation(t0), 0.0)

    def extrema(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Exact (min (d,), time of min (d,), max (d,), time of max (d,)) of every joint."""
        lo, tlo, hi, thi = (np.empty(self.dim) for _ in range(4))
        for j, (c, v, _) in enumerate(self._tables()):
            a, b = int(np.argmin(v)), int(np.argmax(v))
            lo[j], tlo[j], hi[j], thi[j] = v[a], c[a], v[b], c[b]
        return lo, tlo, hi, thi
