"""Segmentation into straight joint-space lines q[a] -> q[b]: the Euclidean baseline of the
search in :mod:`.search`."""

from __future__ import annotations

import time

import torch

from geodesic_transfer.errors import SegmentationError
from geodesic_transfer.segmentation.search import (
    Segmentation,
    SegmentationSearch,
    as_metric,
    check_trajectory,
    cumulative_length,
    frame_deviations,
    frame_metrics,
    max_deviation,
    run_search,
    segment_frames,
)

__all__ = ["segment_euclidean"]


class LineEvaluator:
    """Deviation of recorded frames from the straight joint-space line q[a] -> q[b]."""

    def __init__(self, q: torch.Tensor, search: SegmentationSearch, G: torch.Tensor | None):
        self.q = q
        self.search = search
        self.G = G  # (T, d, d) for distance='riemannian'
        self.cum = cumulative_length(q)  # the line has constant Euclidean speed

    def __call__(self, a: int, ends: list[int]) -> tuple[torch.Tensor, torch.Tensor]:
        sf = segment_frames(a, ends, self.cum, self.search.parameter)
        q_a, q_b = self.q[a], self.q[torch.as_tensor(ends)]
        c = q_a + sf.s[..., None] * (q_b - q_a)[:, None, :]
        G_rec = None
        if self.search.distance == "riemannian":
            assert self.G is not None, "distance='riemannian' needs the metric G along the recording"
            G_rec = self.G[sf.frames]
        dev = max_deviation(frame_deviations(self.q[sf.frames], c, G_rec), sf.valid)
        return dev, torch.ones_like(dev, dtype=torch.bool)


def segment_euclidean(
    q: torch.Tensor,
    *,
    tolerance: float,
    distance: str = "joint",
    metric=None,
    parameter: str = "arclength",
    min_segment_frames: int = 5,
    max_segment_frames: int | None = None,
    resolution: int = 1,
    refine_candidates: int = 16,
    initial_candidates: int = 4,
) -> Segmentation:
    """Cut q (T, d) rad into straight joint-space lines (baseline, no solver).

    ``metric`` (e.g. ``KineticEnergyMetric(human_arm)``) is needed for distance='riemannian'.
    Segment lengths in frames; see the module docstring for the search and the deviation.
    """
    started = time.perf_counter()
    metric = as_metric(metric)
    q = check_trajectory(q, None if metric is None else metric.dof)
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
    if distance == "riemannian" and metric is None:
        raise SegmentationError(
            "distance='riemannian' needs the human metric: pass "
            "metric=KineticEnergyMetric(mmm_arm(side, height, mass))."
        )
    G = frame_metrics(metric, q) if distance == "riemannian" else None
    return run_search(q, LineEvaluator(q, search, G), search, "euclidean", started)
