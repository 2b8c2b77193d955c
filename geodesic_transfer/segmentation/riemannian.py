"""Riemannian motion segmentation: cut a human arm trajectory into geodesics of the human metric.

The reference curve of a candidate segment [a, b] is the geodesic between q[a] and q[b] on the
human configuration manifold, i.e. under the kinetic-energy metric M(q) of the MMM arm scaled to
the subject (paper Section VI-A, after Klein et al. 2022). Geodesics come from
:func:`~geodesic_transfer.geodesics.bvp.solve_geodesic`, all candidate ends of one start frame
in ONE batched call, warm-started from the recorded path itself (its points at the knots'
arc-length fractions): a path within tolerance is already close to its geodesic, so the solver
needs few iterations. A warm start stopped early would look optimistically close to the
recording, so a candidate is only accepted on a converged solve: candidates that are within
tolerance but not converged after ``max_iterations`` (25) are solved on (up to 8x longer);
candidates already beyond the tolerance when the iterations run out count as failures.

Arc-length parameters (default) are measured with M on both curves: the recorded polyline
(with M averaged over each step) and the geodesic sampled densely (``dense_points``); a geodesic
is a constant-speed curve under M. The deviation, search and result are those of
:mod:`.euclidean` (see its docstring).

Cost: one segment takes 2-4 batched solves of up to ``refine_candidates`` problems with a
small spline (default K = 3 control points, N = 12 energy samples), about 0.1 s per segment
on one CPU core (take_book_from_shelf_right_arm_01, 13 segments: 1.2 s). Against K = 8,
N = 64 solves the recorded deviations agree to 3.4 mrad (distance 'joint') and 1 mrad
(distance 'riemannian') on take_book_from_shelf_right_arm_01, and to 5.9 mrad (joint) on
hand_to_mouth_right_arm_01 at tolerance 0.15, where two segments reported within it lie up
to 0.154 under the fine solve: the tolerance holds for the small spline's geodesics.

Choice of distance: M gives the light forearm and wrist joints (REz, RWx, RWy: ~0.002-0.007
kg m^2 against ~0.65 for the shoulder) almost no weight, so human-metric geodesics swing them
far from a joint-space line and the geodesic problem is ill-conditioned along them. Under
distance='joint' those joints dominate (and a synthetic geodesic re-segmented with the small
spline does not come out as one segment: the K = 3 spline lies 0.149 rad from the true
geodesic of 61 frames); distance='riemannian' measures deviations in the same metric as the
geodesics and is the consistent choice in theory. The shipped configs use 'joint' at
0.15 rad, our reading of Klein et al. 2022's joint-space tolerance: it keeps the light joints,
and with them the hand, close to the recording, which is what the robot's key poses follow.
Measured on take_book_from_shelf_right_arm_01: 'joint' 0.15 gives 13 geodesics (straight
lines: 10), 'riemannian' 0.05 gives 7 (lines: 9); the transferred M variant then leaves the
joint limits on 12.97 % against 30.9 % of the samples, and its hand is 0.022 against 0.071 m
from the scaled human hand on average.
"""

from __future__ import annotations

import time
from dataclasses import replace

import torch

from geodesic_transfer.errors import SegmentationError
from geodesic_transfer.geodesics.bvp import SolverSettings, solve_geodesic
from geodesic_transfer.metrics.base import Metric
from geodesic_transfer.segmentation.search import (
    Segmentation,
    SegmentationSearch,
    SegmentFrames,
    as_metric,
    check_trajectory,
    cumulative_length,
    frame_deviations,
    frame_metrics,
    max_deviation,
    run_search,
    segment_frames,
)

__all__ = ["SEGMENTATION_SOLVER", "GeodesicEvaluator", "interpolate", "segment_riemannian"]

#: Small splines: enough for sub-0.01 rad deviations on human arm segments, and fast.
SEGMENTATION_SOLVER = SolverSettings(
    num_control_points=3,
    num_samples=12,
    max_iterations=25,
    energy_tolerance=1e-7,
    refinements=0,
)


def interpolate(xp: torch.Tensor, fp: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """Piecewise-linear interpolation per batch row: xp (B, P) non-decreasing, fp (B, P, d),
    x (B, n) -> (B, n, d); x outside [xp_0, xp_-1] is clamped to the ends."""
    P = xp.shape[-1]
    i = torch.searchsorted(xp.contiguous(), x.contiguous(), right=True).clamp(1, P - 1)
    x0, x1 = xp.gather(1, i - 1), xp.gather(1, i)
    span = x1 - x0
    w = torch.where(span > 0, (x - x0) / span.clamp(min=1e-300), torch.zeros_like(x)).clamp(0, 1)
    d = fp.shape[-1]
    f0 = fp.gather(1, (i - 1)[..., None].expand(-1, -1, d))
    f1 = fp.gather(1, i[..., None].expand(-1, -1, d))
    return f0 + w[..., None] * (f1 - f0)


class GeodesicEvaluator:
    """Deviation of the recorded frames a..b from the human-metric geodesic q[a] -> q[b]."""

    def __init__(
        self,
        q: torch.Tensor,
        metric: Metric,
        search: SegmentationSearch,
        settings: SolverSettings,
        G: torch.Tensor,
        dense_points: int = 33,
    ):
        self.q = q
        self.metric = metric
        self.search = search
        self.settings = settings
        self.G = G
        self.cum = cumulative_length(q, G)
        self.t_dense = torch.linspace(0.0, 1.0, dense_points, dtype=torch.float64)
        K = settings.num_control_points
        self.knot_s = torch.arange(1, K + 1, dtype=torch.float64) / (K + 1)
        self.retry_iterations = 8 * settings.max_iterations

    def _solve(self, a: int, goals: torch.Tensor, init: torch.Tensor, settings: SolverSettings):
        return solve_geodesic(
            self.metric, self.q[a].expand(len(goals), -1), goals, settings, initial_control_points=init
        )

    def _deviation(self, spline, sf: SegmentFrames, rows: torch.Tensor) -> torch.Tensor:
        d = self.q.shape[1]
        with torch.no_grad():
            dense = spline.positions(self.t_dense)  # (B, P, d)
            B = dense.shape[0]
            if self.search.parameter == "arclength":
                G = self.metric.metric_tensor(dense.reshape(-1, d)).reshape(B, -1, d, d)
                sigma = cumulative_length(dense, G)
                total = sigma[:, -1:]
                sigma = torch.where(total > 1e-12, sigma / total.clamp(min=1e-300), self.t_dense.expand(B, -1))
            else:
                sigma = self.t_dense.expand(B, -1)
            frames = sf.frames[rows]
            c = interpolate(sigma, dense, sf.s[rows])
            G_rec = self.G[frames] if self.search.distance == "riemannian" else None
            return max_deviation(frame_deviations(self.q[frames], c, G_rec), sf.valid[rows])

    def __call__(self, a: int, ends: list[int]) -> tuple[torch.Tensor, torch.Tensor]:
        sf = segment_frames(a, ends, self.cum, self.search.parameter)
        B = len(ends)
        goals = self.q[torch.as_tensor(ends)]
        init = interpolate(sf.s, self.q[sf.frames], self.knot_s.expand(B, -1))  # (B, K, d)
        solution = self._solve(a, goals, init, self.settings)
        everyone = torch.arange(B)
        dev = self._deviation(solution.spline, sf, everyone)
        ok = solution.converged.clone()
        # a warm start stopped early looks too close to the recording: finish the solves of
        # candidates that would pass before trusting them
        retry = torch.nonzero(~ok & (dev <= self.search.tolerance)).flatten()
        if len(retry):
            longer = replace(self.settings, max_iterations=self.retry_iterations)
            more = self._solve(a, goals[retry], solution.spline.control_points[retry], longer)
            dev[retry] = self._deviation(more.spline, sf, retry)
            ok[retry] = more.converged
        return dev, ok


def segment_riemannian(
    q: torch.Tensor,
    metric,
    *,
    tolerance: float,
    distance: str = "joint",
    parameter: str = "arclength",
    min_segment_frames: int = 5,
    max_segment_frames: int | None = None,
    resolution: int = 1,
    refine_candidates: int = 16,
    initial_candidates: int = 4,
    settings: SolverSettings | None = None,
) -> Segmentation:
    """Cut q (T, d) rad into geodesics of ``metric`` (a :class:`Metric`, or a human/robot arm
    with a ``mass_matrix``, wrapped as :class:`KineticEnergyMetric`).

    ``tolerance``: rad for distance='joint' (norm over the joints), sqrt(kg) m for
    'riemannian'. ``settings``: the geodesic solver's (default :data:`SEGMENTATION_SOLVER`).
    """
    started = time.perf_counter()
    if metric is None:
        raise SegmentationError(
            "Riemannian segmentation needs the human metric: pass "
            "KineticEnergyMetric(mmm_arm(side, height, mass)) or the HumanArm itself."
        )
    metric = as_metric(metric)
    q = check_trajectory(q, metric.dof)
    search = SegmentationSearch.from_arguments(
        q.shape[0],
        tolerance,
        distance,
        parameter,
        min_segment_frames,
        max_segment_frames,
        resolution,
        refine_candidates,
        initial_candidates,
    )
    settings = settings or SEGMENTATION_SOLVER
    evaluator = GeodesicEvaluator(q, metric, search, settings, frame_metrics(metric, q))
    return run_search(q, evaluator, search, "riemannian", started)
