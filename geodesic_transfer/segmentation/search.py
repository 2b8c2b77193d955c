"""The segmentation search shared by both methods: the result, the validation, the deviation
of recorded frames from a reference curve and the greedy search over segment ends.

A recorded joint trajectory q (T, d) is cut into consecutive segments [a, b] (frame indices,
both ends shared with the neighbours). A segment is *within tolerance* when the recorded frames
a..b stay close to the reference curve c_ab between q[a] and q[b]:

    deviation(a, b) = max_{a <= k <= b}  dist( q[k], c_ab(s_k) ),

with s_k in [0, 1] the frame's normalised parameter and ``dist`` one of

* ``'joint'``:       |q[k] - c|_2 in rad (Euclidean norm over the d joints);
* ``'riemannian'``:  sqrt((q[k] - c)^T M(q[k]) (q[k] - c)) with the human kinetic-energy metric
  M (units sqrt(kg) m; with the KIT placeholder mass of 100 kg the values scale with sqrt(mass)).

Parameters s_k (``parameter``):

* ``'arclength'`` (default): the normalised arc length of the recorded path from q[a] to q[k]
  compared with the normalised arc length along the reference curve, both measured with the
  method's own metric (Euclidean for lines, M for geodesics). This compares path *shapes* and is
  insensitive to how fast the subject moved along them (a geodesic has constant speed; a human
  motion accelerates and decelerates).
* ``'time'``: s_k = (k - a) / (b - a) against the curve's own parameter (a constant-speed curve).

Search (:func:`grow_segments`): starting at a = 0, a segment grows while it stays within
tolerance; its end b is the last evaluated candidate before the first evaluated failure, and
the next segment starts at b. Candidates are evaluated in batches (one batched geodesic solve
each): lengths min, 2 min, 4 min, ... (doubling, ``initial_candidates`` per batch, until one
fails or the longest allowed length is reached), then up to ``refine_candidates`` evenly spaced
ends inside the bracket (last success, first failure), repeated until the bracket is
``resolution`` frames wide (default 1: the boundary is exact to the frame).
Every chosen segment was itself evaluated, so its recorded ``max_deviation`` is exact (w.r.t. the
reference curve), and it is <= tolerance unless the minimum length already fails (then the
minimum-length segment is kept and its larger deviation is reported). The last segment is never
shorter than the minimum: ends b leaving a remainder T - 1 - b in (0, min) are skipped. A
remainder that fails but is too short to split (< 2 min frames) is the one place where the
greedy cut can be beaten: the last two segments are then cut again into the fewest segments
that are all within tolerance, when such a cut exists (a window of at most 6 min frames;
measured on take_book_from_shelf_right_arm_02 at tolerance 0.03: (322, 328, 337), the last
at 0.0335, becomes (322, 327, 332, 337) at 0.0239 / 0.0198 / 0.0154).

The methods give the evaluator of candidate segments: straight lines (:mod:`.euclidean`) or
geodesics (:mod:`.riemannian`).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import torch

from geodesic_transfer.errors import MotionError, SegmentationError
from geodesic_transfer.metrics.base import Metric
from geodesic_transfer.metrics.kinetic import KineticEnergyMetric

__all__ = [
    "DISTANCES",
    "PARAMETERS",
    "Segmentation",
    "SegmentationSearch",
    "ToleranceWarning",
    "grow_segments",
]

DISTANCES = ("joint", "riemannian")
PARAMETERS = ("arclength", "time")


@dataclass(frozen=True)
class Segmentation:
    """Boundaries of a trajectory cut into geodesics (or lines) and how well each one fits.

    ``boundaries``: frame indices b_0 = 0 < b_1 < ... < b_G = T - 1 (segment g runs from
    b_g to b_{g+1}); ``max_deviation``: (G,) largest deviation of the recorded frames from the
    segment's reference curve, in the units of ``distance`` (rad for 'joint');
    ``tolerance``: the bound used; ``method``: 'riemannian' (human-metric geodesics) or
    'euclidean' (straight joint-space lines); ``parameter``: 'arclength' or 'time';
    ``evaluations``: number of candidate segments evaluated; ``seconds``: wall time.
    """

    boundaries: tuple[int, ...]
    max_deviation: tuple[float, ...]
    tolerance: float
    distance: str
    method: str
    parameter: str = "arclength"
    evaluations: int = field(default=0, compare=False)
    seconds: float = field(default=0.0, compare=False)

    @property
    def num_segments(self) -> int:
        return len(self.boundaries) - 1

    @property
    def num_frames(self) -> int:
        return self.boundaries[-1] + 1

    @property
    def segments(self) -> tuple[tuple[int, int], ...]:
        """(start, end) frame pairs, one per segment."""
        return tuple(zip(self.boundaries[:-1], self.boundaries[1:], strict=True))

    @property
    def lengths(self) -> tuple[int, ...]:
        """Segment lengths in frames (end - start)."""
        return tuple(b - a for a, b in self.segments)

    @property
    def worst_deviation(self) -> float:
        return max(self.max_deviation) if self.max_deviation else 0.0

    @property
    def within_tolerance(self) -> bool:
        return self.worst_deviation <= self.tolerance

    def summary(self) -> dict:
        """Plain numbers for printing / JSON."""
        return {
            "method": self.method,
            "distance": self.distance,
            "tolerance": self.tolerance,
            "segments": self.num_segments,
            "boundaries": list(self.boundaries),
            "max_deviation": round(self.worst_deviation, 6),
            "evaluations": self.evaluations,
            "seconds": round(self.seconds, 3),
        }


@dataclass(frozen=True)
class SegmentationSearch:
    """Validated search parameters (frames); see the module docstring."""

    tolerance: float
    distance: str
    parameter: str
    min_frames: int
    max_frames: int
    resolution: int
    refine_candidates: int
    initial_candidates: int = 4

    @classmethod
    def from_arguments(
        cls,
        num_frames: int,
        tolerance: float,
        distance: str,
        parameter: str,
        min_segment_frames: int,
        max_segment_frames: int | None,
        resolution: int,
        refine_candidates: int,
        initial_candidates: int = 4,
    ) -> SegmentationSearch:
        try:
            tol = float(tolerance)
        except (TypeError, ValueError):
            tol = float("nan")
        if not (math.isfinite(tol) and tol > 0):
            raise SegmentationError(
                f"segmentation tolerance must be a positive finite number, got {tolerance!r}; "
                "give it in rad for distance='joint' (e.g. 0.1) or in sqrt(kg) m for "
                "distance='riemannian'."
            )
        if distance not in DISTANCES:
            raise SegmentationError(
                f"unknown segmentation distance {distance!r}; valid distances are: "
                f"{', '.join(repr(d) for d in DISTANCES)}."
            )
        if parameter not in PARAMETERS:
            raise SegmentationError(
                f"unknown segmentation parameter {parameter!r}; valid parameters are: "
                f"{', '.join(repr(p) for p in PARAMETERS)}."
            )
        for name, value in (
            ("min_segment_frames", min_segment_frames),
            ("resolution", resolution),
            ("refine_candidates", refine_candidates),
            ("initial_candidates", initial_candidates),
        ):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise SegmentationError(f"{name} must be an integer >= 1, got {value!r}.")
        max_frames = num_frames - 1 if max_segment_frames is None else max_segment_frames
        if isinstance(max_frames, bool) or not isinstance(max_frames, int):
            raise SegmentationError(f"max_segment_frames must be an integer or None, got {max_segment_frames!r}.")
        if max_segment_frames is None and max_frames < 2 * min_segment_frames:
            raise SegmentationError(
                f"the motion has {num_frames} frames; segmenting it with min_segment_frames="
                f"{min_segment_frames} needs at least {2 * min_segment_frames + 1} (take a longer "
                "slice of the motion or a smaller min_segment_frames)."
            )
        if max_frames < 2 * min_segment_frames:
            raise SegmentationError(
                f"max_segment_frames={max_frames} must be at least twice min_segment_frames="
                f"{min_segment_frames} (so the last segment can always respect the minimum)."
            )
        return cls(
            tol, distance, parameter, min_segment_frames, max_frames, resolution, refine_candidates, initial_candidates
        )


def check_trajectory(q, dof: int | None = None) -> torch.Tensor:
    """q as a (T, d) float64 tensor with T >= 2 finite frames; MotionError otherwise."""
    if not isinstance(q, torch.Tensor):
        try:
            q = torch.as_tensor(q, dtype=torch.float64)
        except (TypeError, ValueError, RuntimeError) as error:
            raise MotionError(
                f"the joint trajectory must be a (T, d) array of floats, got {type(q).__name__}."
            ) from error
    if q.dim() != 2 or q.shape[0] < 2:
        raise MotionError(
            f"the joint trajectory must have shape (T, d) with T >= 2 frames, got "
            f"{tuple(q.shape)}; segment a motion with at least two frames."
        )
    if dof is not None and q.shape[1] != dof:
        raise MotionError(
            f"the joint trajectory has {q.shape[1]} joints but the metric has {dof}; pass the "
            "arm's joints in chain order (HumanArm.arm_configuration)."
        )
    q = q.detach().to(torch.float64)
    if not bool(torch.isfinite(q).all()):
        bad = torch.nonzero(~torch.isfinite(q).all(-1)).flatten()[:10].tolist()
        raise MotionError(
            f"the joint trajectory has NaN/inf at frame(s) {bad}; repair or cut those frames "
            "(load_motion(..., repair_nan=True) interpolates short gaps; a config's "
            "scene.motion.repair_nan)."
        )
    return q


def frame_metrics(metric, q: torch.Tensor, chunk: int = 1024) -> torch.Tensor:
    """G(q[k]) for all frames, (T, d, d), without gradients."""
    with torch.no_grad():
        return torch.cat([metric.metric_tensor(q[i : i + chunk]) for i in range(0, len(q), chunk)])


def cumulative_length(q: torch.Tensor, G: torch.Tensor | None = None) -> torch.Tensor:
    """Cumulative arc length (..., T) of polylines q (..., T, d): Euclidean, or with the
    metric G (..., T, d, d) averaged over each step's two ends."""
    dq = q[..., 1:, :] - q[..., :-1, :]
    if G is None:
        step = torch.linalg.norm(dq, dim=-1)
    else:
        Gm = 0.5 * (G[..., 1:, :, :] + G[..., :-1, :, :])
        step = torch.einsum("...ki,...kij,...kj->...k", dq, Gm, dq).clamp(min=0).sqrt()
    return torch.cat([step.new_zeros(step.shape[:-1] + (1,)), torch.cumsum(step, -1)], -1)


@dataclass
class SegmentFrames:
    """The recorded frames of B candidate segments (a, b_j), padded to n = max length + 1."""

    frames: torch.Tensor  # (B, n) long, frame index (padded with b_j)
    valid: torch.Tensor  # (B, n) bool
    s: torch.Tensor  # (B, n) normalised parameter of each frame in [0, 1]


def segment_frames(a: int, ends: Sequence[int], cum: torch.Tensor, parameter: str) -> SegmentFrames:
    """Frames a..b_j of each candidate and their normalised parameters s (arc length or time)."""
    ends_t = torch.as_tensor(list(ends), dtype=torch.long)
    n = int(ends_t.max()) - a + 1
    offsets = torch.arange(n)
    frames = a + offsets[None, :]
    valid = frames <= ends_t[:, None]
    frames = torch.minimum(frames, ends_t[:, None])
    span_t = (ends_t - a).to(torch.float64)
    s_time = (frames - a).to(torch.float64) / span_t[:, None]
    if parameter == "time":
        return SegmentFrames(frames, valid, s_time)
    total = cum[ends_t] - cum[a]
    s_arc = (cum[frames] - cum[a]) / total.clamp(min=1e-300)[:, None]
    # a path that does not move has no arc length: fall back to time
    still = total <= 1e-12
    s = torch.where(still[:, None], s_time, s_arc)
    return SegmentFrames(frames, valid, s.clamp(0.0, 1.0))


def frame_deviations(q_rec: torch.Tensor, c: torch.Tensor, G_rec: torch.Tensor | None) -> torch.Tensor:
    """dist(q_rec, c) per frame: q_rec, c (B, n, d), G_rec (B, n, d, d) or None -> (B, n)."""
    delta = q_rec - c
    if G_rec is None:
        return torch.linalg.norm(delta, dim=-1)
    return torch.einsum("bni,bnij,bnj->bn", delta, G_rec, delta).clamp(min=0).sqrt()


def max_deviation(dev: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Max over the valid frames of each candidate, (B,)."""
    return torch.where(valid, dev, torch.zeros_like(dev)).max(-1).values


#: evaluate(a, ends) -> (max deviation (B,), trustworthy (B,) bool); untrustworthy = failure
Evaluator = Callable[[int, list[int]], tuple[torch.Tensor, torch.Tensor]]


def as_metric(metric):
    """A :class:`Metric` as is; a human or robot arm (anything with a ``mass_matrix``) as its
    :class:`KineticEnergyMetric`; None stays None."""
    if metric is None or isinstance(metric, Metric):
        return metric
    if not hasattr(metric, "mass_matrix"):
        raise SegmentationError(f"metric must be a Metric or an arm with a mass_matrix, got {type(metric).__name__}.")
    return KineticEnergyMetric(metric)


class ToleranceWarning(UserWarning):
    """A segmentation has segments beyond its tolerance (even the shortest allowed ones)."""


def run_search(q: torch.Tensor, evaluator: Evaluator, search: SegmentationSearch, method: str, started: float):
    """Grow the segments of q with ``evaluator`` and package them as a :class:`Segmentation`;
    a :class:`ToleranceWarning` names the segments beyond the tolerance, if any."""
    boundaries, deviations, evaluations = grow_segments(q.shape[0], evaluator, search)
    beyond = [g for g, d in enumerate(deviations) if d > search.tolerance]
    if beyond:
        worst = max(beyond, key=lambda g: deviations[g])
        warnings.warn(
            ToleranceWarning(
                f"{len(beyond)} of {len(deviations)} segments exceed the segmentation tolerance "
                f"{search.tolerance:g} ({search.distance}); the worst, frames {boundaries[worst]}-"
                f"{boundaries[worst + 1]}, deviates {deviations[worst]:.4g}; no segment is shorter "
                f"than min_segment_frames={search.min_frames}: raise the tolerance (a config's "
                "scene.motion.tolerance) or lower min_segment_frames"
            ),
            stacklevel=3,
        )
    return Segmentation(
        boundaries,
        deviations,
        search.tolerance,
        search.distance,
        method,
        search.parameter,
        evaluations,
        time.perf_counter() - started,
    )


def grow_segments(num_frames: int, evaluate: Evaluator, search: SegmentationSearch):
    """Greedy segmentation (module docstring); returns (boundaries, max deviations, evaluations)."""
    last = num_frames - 1
    boundaries, deviations = [0], []
    evaluations = 0
    a = 0
    while a < last:
        upper = min(a + search.max_frames, last - search.min_frames)  # largest end before `last`
        whole = last - a <= search.max_frames
        cache: dict[int, tuple[float, bool]] = {}

        def run(ends: list[int], a=a, cache=cache) -> None:
            nonlocal evaluations
            todo = [b for b in ends if b not in cache]
            if todo:
                dev, ok = evaluate(a, todo)
                evaluations += len(todo)
                for b, d, o in zip(todo, dev.tolist(), ok.tolist(), strict=True):
                    cache[b] = (d, bool(o) and d <= search.tolerance)

        good, bad = None, None
        length, exhausted = search.min_frames, False
        while bad is None and not exhausted:
            batch: list[int] = []
            while len(batch) < search.initial_candidates and a + length <= upper:
                batch.append(a + length)
                length *= 2
            if a + length > upper:
                exhausted = True
                if upper >= a + search.min_frames and (not batch or batch[-1] != upper):
                    if good is None or upper > good:
                        batch.append(upper)
                if whole:
                    batch.append(last)
            run(batch)
            for b in batch:
                if not cache[b][1]:
                    bad = b
                    break
                good = b
        if good is None:
            good = bad  # even the shortest allowed segment fails: keep it, report it
        elif bad is not None:
            while True:
                lo, hi = good + 1, min(bad - 1, upper)
                if hi < lo or bad - good <= search.resolution:
                    break
                count = min(search.refine_candidates, hi - lo + 1)
                ends = sorted({round(lo + i * (hi - lo) / max(count - 1, 1)) for i in range(count)})
                run(ends)
                failures = [b for b in ends if not cache[b][1]]
                if failures:
                    bad = failures[0]
                    good = max([good] + [b for b in ends if b < bad])
                else:
                    good = ends[-1]
        assert good is not None  # every batch holds an end: `last` when the rest is short, else `upper`
        boundaries.append(good)
        deviations.append(cache[good][0])
        a = good
    if len(deviations) >= 2 and deviations[-1] > search.tolerance and last - boundaries[-2] < 2 * search.min_frames:
        # the remainder was too short to split and fails: re-split the last two segments
        cut, cut_deviations, spent = _resplit_tail(boundaries[-3], last, evaluate, search)
        evaluations += spent
        if cut is not None:
            boundaries = boundaries[:-2] + list(cut)
            deviations = deviations[:-2] + list(cut_deviations)
    return tuple(boundaries), tuple(deviations), evaluations


TAIL_WINDOW = 6  # the tail re-split looks at windows of at most this many x min_segment_frames


def _resplit_tail(start: int, last: int, evaluate: Evaluator, search: SegmentationSearch):
    """The frames start..last (the last two greedy segments, the last one over tolerance and
    too short to split) cut into the fewest segments of at least ``min_frames`` that are all
    within tolerance, the earlier segments as long as possible (as the greedy search cuts);
    (boundaries after ``start``, their deviations, evaluations), or (None, None, evaluations)
    when there is no such cut or the window is longer than ``TAIL_WINDOW`` x min_frames.
    Every segment from a frame that a within-tolerance cut from ``start`` reaches is
    evaluated once: one batched call per such start frame."""
    lo, tol = search.min_frames, search.tolerance
    if last - start > TAIL_WINDOW * lo:
        return None, None, 0
    ok: dict[int, dict[int, float]] = {}  # start -> {end: deviation} of the segments within tolerance
    evaluations = 0
    reachable = {start}  # frames that segments within tolerance reach from start
    for a in range(start, last - lo + 1):
        if a not in reachable:
            continue
        ends = [b for b in range(a + lo, min(last, a + search.max_frames) + 1) if last - b == 0 or last - b >= lo]
        if not ends:
            continue
        dev, good = evaluate(a, ends)
        evaluations += len(ends)
        ok[a] = {b: d for b, d, g in zip(ends, dev.tolist(), good.tolist(), strict=True) if g and d <= tol}
        reachable.update(ok[a])
    # fewest segments from each frame to `last` (backwards), preferring long first segments
    best: dict[int, tuple[int, ...] | None] = {last: ()}
    for a in range(last - 1, start - 1, -1):
        options = [(b,) + rest for b in ok.get(a, {}) if (rest := best.get(b)) is not None]
        best[a] = min(options, key=lambda cut: (len(cut), [-x for x in cut])) if options else None
    cut = best.get(start)
    if cut is None:
        return None, None, evaluations
    starts = (start,) + cut[:-1]
    return cut, tuple(ok[a][b] for a, b in zip(starts, cut, strict=True)), evaluations
