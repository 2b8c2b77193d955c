"""Segmentation of arm trajectories into human-metric geodesics (and the Euclidean baseline).

Real data: take_book_from_shelf_right_arm_01 (right arm) and wave_left01 (LEFT arm). Synthetic:
a trajectory that is a human-metric geodesic is one segment; two geodesics joined at a kink are
two segments with the boundary at the kink.
"""

from __future__ import annotations

import pytest
import torch

from geodesic_transfer.errors import MotionError, SegmentationError
from geodesic_transfer.geodesics.bvp import SolverSettings, solve_geodesic
from geodesic_transfer.human import mmm_arm
from geodesic_transfer.metrics import KineticEnergyMetric
from geodesic_transfer.motion import load_motion
from geodesic_transfer.segmentation import (
    Segmentation,
    segment_euclidean,
    segment_motion,
    segment_riemannian,
    segment_trajectory,
)

MOTIONS = {
    "take_book": ("take_book_from_shelf_right_arm_01", "right"),
    "wave_left": ("wave_left01", "left"),
}
#: distance='joint' tolerances (rad); below ~0.1 rad the wrist jitter of the recordings (up to
#: 0.07 rad frame to frame) makes even 5-frame segments fail.
RIEMANNIAN_TOLERANCES = (0.15, 0.2)
EUCLIDEAN_TOLERANCES = (0.1, 0.15, 0.2)
#: segments observed with the default settings; Euclidean counts are exact (no solver), the
#: Riemannian ones may move by one or two when the geodesic solver changes.
EXPECTED_EUCLIDEAN = {"take_book": (15, 10, 9), "wave_left": (19, 13, 11)}
EXPECTED_RIEMANNIAN = {"take_book": (13, 11), "wave_left": (22, 18)}


@pytest.fixture(scope="module")
def recorded(shared_data):
    out = {}
    for key, (name, side) in MOTIONS.items():
        motion = load_motion(shared_data / "kit" / f"{name}.xml")
        arm = mmm_arm(side, motion.subject_height, motion.subject_mass)
        out[key] = (motion, side, arm, arm.arm_configuration(motion))
    return out


@pytest.fixture(scope="module")
def segmentations(recorded):
    """{(motion, method, tolerance): Segmentation} with distance='joint'."""
    out = {}
    for key, (_, _, arm, q) in recorded.items():
        for tol in EUCLIDEAN_TOLERANCES:
            out[key, "euclidean", tol] = segment_euclidean(q, tolerance=tol)
        for tol in RIEMANNIAN_TOLERANCES:
            out[key, "riemannian", tol] = segment_riemannian(q, arm, tolerance=tol)
    for (key, method, tol), s in sorted(out.items()):
        print(
            f"{key:9s} {method:10s} tol {tol:.2f} rad: {s.num_segments:2d} segments, "
            f"max deviation {s.worst_deviation:.4f} rad, {s.evaluations} evaluations, "
            f"{s.seconds:.2f} s"
        )
    return out


def _check_structure(s: Segmentation, num_frames: int):
    assert s.boundaries[0] == 0 and s.boundaries[-1] == num_frames - 1
    assert all(b > a for a, b in s.segments)
    assert len(s.max_deviation) == s.num_segments
    assert min(s.lengths) >= 5  # min_segment_frames


@pytest.mark.realdata
@pytest.mark.parametrize("key", list(MOTIONS))
def test_real_motion_segment_counts_and_deviation(segmentations, recorded, key):
    num_frames = recorded[key][3].shape[0]
    counts = {}
    plan = (("euclidean", EUCLIDEAN_TOLERANCES), ("riemannian", RIEMANNIAN_TOLERANCES))
    for method, tols in plan:
        counts[method] = []
        for tol in tols:
            s = segmentations[key, method, tol]
            _check_structure(s, num_frames)
            assert s.method == method and s.distance == "joint" and s.tolerance == tol
            assert s.worst_deviation <= tol, (key, method, tol, s.max_deviation)
            counts[method].append(s.num_segments)
        # smaller tolerance -> more segments
        assert counts[method] == sorted(counts[method], reverse=True)
        assert len(set(counts[method])) == len(counts[method])
    assert tuple(counts["euclidean"]) == EXPECTED_EUCLIDEAN[key]
    for got, want in zip(counts["riemannian"], EXPECTED_RIEMANNIAN[key], strict=True):
        assert abs(got - want) <= 2, (key, counts["riemannian"])


@pytest.mark.realdata
def test_riemannian_distance_on_real_motion(recorded):
    """Measured with the human metric itself, the reaching motion is closer to human-metric
    geodesics than to joint-space lines: fewer geodesic segments than line segments."""
    _, _, arm, q = recorded["take_book"]
    metric = KineticEnergyMetric(arm)
    riem = segment_riemannian(q, metric, tolerance=0.05, distance="riemannian")
    eucl = segment_euclidean(q, tolerance=0.05, distance="riemannian", metric=metric)
    print(
        f"take_book distance=riemannian tol 0.05: riemannian {riem.num_segments} segments "
        f"(max {riem.worst_deviation:.4f}), euclidean {eucl.num_segments} "
        f"(max {eucl.worst_deviation:.4f})"
    )
    assert riem.worst_deviation <= 0.05 and eucl.worst_deviation <= 0.05
    assert riem.num_segments < eucl.num_segments
    assert 5 <= riem.num_segments <= 9 and eucl.num_segments == 9


@pytest.mark.realdata
def test_segment_motion_matches_trajectory_call(recorded, segmentations):
    motion, side, _, _ = recorded["take_book"]
    s = segment_motion(motion, side, tolerance=0.1, method="euclidean")
    assert s == segmentations["take_book", "euclidean", 0.1]


# ------------------------------------------------------------------------------ synthetic
@pytest.fixture(scope="module")
def synthetic():
    """Two accurate human-metric geodesics q0 -> q1 -> q2 (61 frames each, sharing q1)."""
    arm = mmm_arm("right", 1.8, 100.0)
    metric = KineticEnergyMetric(arm)
    q0 = torch.tensor([0.2, 0.3, -0.4, 0.6, 0.2, -0.2, 0.2], dtype=torch.float64)
    q1 = torch.tensor([1.2, 0.5, -0.8, 1.4, 0.6, 0.0, -0.1], dtype=torch.float64)
    q2 = torch.tensor([0.6, -0.2, -0.3, 0.4, -0.2, -0.3, 0.4], dtype=torch.float64)
    fine = SolverSettings(
        num_control_points=8, num_samples=64, max_iterations=400, energy_tolerance=1e-12, gradient_tolerance=1e-10
    )
    sol = solve_geodesic(metric, torch.stack([q0, q1]), torch.stack([q1, q2]), fine)
    assert bool(sol.converged.all())
    t = torch.linspace(0.0, 1.0, 61, dtype=torch.float64)  # constant speed: time = arc length
    paths = sol.positions(t)
    return arm, metric, paths[0], torch.cat([paths[0], paths[1][1:]])


def test_a_geodesic_is_one_segment(synthetic):
    arm, metric, geodesic, _ = synthetic
    line = geodesic[0] + torch.linspace(0, 1, 61, dtype=torch.float64)[:, None] * (geodesic[-1] - geodesic[0])
    assert float((geodesic - line).norm(dim=-1).max()) > 1.0  # far from a straight line
    for tol in (0.01, 0.02):
        s = segment_riemannian(geodesic, metric, tolerance=tol, distance="riemannian")
        assert s.boundaries == (0, 60), s
        assert s.worst_deviation <= tol
        baseline = segment_euclidean(geodesic, tolerance=tol, distance="riemannian", metric=metric)
        assert baseline.num_segments >= 5
        print(
            f"geodesic, tol {tol}: riemannian 1 segment (max {s.worst_deviation:.4f}), "
            f"euclidean {baseline.num_segments}"
        )


def test_kinked_geodesics_are_two_segments_split_at_the_kink(synthetic):
    _, metric, _, kinked = synthetic
    for tol in (0.01, 0.02):
        s = segment_riemannian(kinked, metric, tolerance=tol, distance="riemannian")
        assert s.num_segments == 2, s
        assert abs(s.boundaries[1] - 60) <= 2
        assert s.worst_deviation <= tol


def test_time_parameter_and_dispatch(synthetic):
    arm, metric, geodesic, _ = synthetic
    s = segment_trajectory(geodesic, arm, tolerance=0.02, method="riemannian", distance="riemannian", parameter="time")
    assert s.parameter == "time" and s.num_segments == 1
    e = segment_trajectory(geodesic, None, tolerance=0.2, method="euclidean")
    assert e.method == "euclidean"
    direct = segment_euclidean(geodesic, tolerance=0.2)  # the dispatch calls the euclidean segmenter
    assert e.boundaries == direct.boundaries and e.num_segments == direct.num_segments


def test_stationary_trajectory_is_one_segment():
    q = torch.zeros(30, 7, dtype=torch.float64) + 0.3
    arm = mmm_arm("left", 1.7, 70.0)
    s = segment_riemannian(q, arm, tolerance=0.01)
    assert s.boundaries == (0, 29) and s.worst_deviation < 1e-9
    assert segment_euclidean(q, tolerance=0.01).boundaries == (0, 29)


# ------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize("tolerance", [0.0, -0.1, float("nan"), "x"])
def test_non_positive_tolerance_is_rejected(tolerance):
    q = torch.zeros(20, 7, dtype=torch.float64)
    for call in (
        lambda: segment_euclidean(q, tolerance=tolerance),
        lambda: segment_riemannian(q, mmm_arm("right", 1.8, 100.0), tolerance=tolerance),
    ):
        with pytest.raises(SegmentationError, match="tolerance must be a positive finite number"):
            call()


def test_bad_options_are_rejected():
    q = torch.zeros(20, 7, dtype=torch.float64)
    with pytest.raises(SegmentationError, match="unknown segmentation distance 'cosine'"):
        segment_euclidean(q, tolerance=0.1, distance="cosine")
    with pytest.raises(SegmentationError, match="unknown segmentation method 'spline'"):
        segment_trajectory(q, None, tolerance=0.1, method="spline")
    with pytest.raises(SegmentationError, match="needs the human metric"):
        segment_euclidean(q, tolerance=0.1, distance="riemannian")
    with pytest.raises(SegmentationError, match="at least twice min_segment_frames"):
        segment_euclidean(q, tolerance=0.1, min_segment_frames=8, max_segment_frames=10)
    # a motion too short to segment is named as such (not by a parameter the caller never set)
    with pytest.raises(SegmentationError, match="the motion has 10 frames; .* needs at least 11"):
        segment_euclidean(q[:10], tolerance=0.1)
    with pytest.raises(MotionError, match="T >= 2 frames"):
        segment_euclidean(q[:1], tolerance=0.1)
    with pytest.raises(MotionError, match="has 6 joints but the metric has 7"):
        segment_riemannian(q[:, :6], mmm_arm("right", 1.8, 100.0), tolerance=0.1)


@pytest.mark.realdata
def test_unknown_arm_is_rejected(recorded):
    motion = recorded["take_book"][0]
    with pytest.raises(SegmentationError, match="unknown arm 'both'"):
        segment_motion(motion, "both", tolerance=0.1)


def test_a_failing_tail_too_short_to_split_is_cut_again():
    """Deviation 0.1 per frame, tolerance 1.0, at least 8 frames: the greedy cut (0, 10, 20,
    35) leaves a last segment of 15 frames at 1.5 that it cannot split (< 2 x 8); the last two
    segments are cut again into the fewest within tolerance, the first ones longest."""
    from geodesic_transfer.segmentation.search import SegmentationSearch, grow_segments

    search = SegmentationSearch.from_arguments(36, 1.0, "joint", "arclength", 8, None, 1, 16, 4)

    def linear(a, ends):
        return torch.tensor([0.1 * (b - a) for b in ends], dtype=torch.float64), torch.ones(len(ends), dtype=torch.bool)

    boundaries, deviations, _ = grow_segments(36, linear, search)
    assert boundaries == (0, 10, 19, 27, 35)
    assert deviations == pytest.approx((1.0, 0.9, 0.8, 0.8)) and max(deviations) <= 1.0

    # where no cut helps (every segment fails), the greedy result is kept as it was
    def failing(a, ends):
        return (
            torch.full((len(ends),), 2.0, dtype=torch.float64),
            torch.ones(len(ends), dtype=torch.bool),
        )

    kept, _, _ = grow_segments(36, failing, search)
    assert kept[-1] == 35 and all(b - a >= 8 for a, b in zip(kept[:-1], kept[1:], strict=True))
    assert kept == (0, 8, 16, 24, 35)  # the greedy cut: shortest segments, the rest in the last


def test_an_unconverged_solve_is_not_accepted_as_within_tolerance():
    """A candidate whose geodesic solve did not converge is a failure even when its deviation
    looks small: ends beyond frame 12 report 0.01 but not converged, so no segment ends there."""
    from geodesic_transfer.segmentation.search import SegmentationSearch, grow_segments

    search = SegmentationSearch.from_arguments(40, 1.0, "joint", "arclength", 4, None, 1, 16, 4)

    def evaluate(a, ends):
        ends_t = torch.tensor(ends)
        return torch.full((len(ends),), 0.01, dtype=torch.float64), (ends_t - a) <= 12

    boundaries, deviations, _ = grow_segments(40, evaluate, search)
    assert all(b - a <= 12 for a, b in zip(boundaries[:-1], boundaries[1:], strict=True))
    assert boundaries[1] == 12 and max(deviations) == 0.01


def test_segments_beyond_the_tolerance_are_named_in_a_warning():
    """A zig-zag of 4-frame teeth cannot be cut within 0.01 rad into segments of at least 5
    frames: the segmentation is returned, with a ToleranceWarning naming the worst segment and
    the fix (it used to be returned silently); a smooth line gives no warning."""
    import warnings

    from geodesic_transfer.segmentation.search import ToleranceWarning

    t = torch.arange(40, dtype=torch.float64)
    teeth = torch.stack([0.05 * (t % 4 - 1.5).abs()] + [0.01 * t] * 6, -1)
    with pytest.warns(ToleranceWarning, match=r"segments exceed the segmentation tolerance 0.01 \(joint\)") as caught:
        s = segment_euclidean(teeth, tolerance=0.01)
    assert not s.within_tolerance
    worst = max(range(s.num_segments), key=lambda g: s.max_deviation[g])
    a, b = s.segments[worst]
    message = str(caught[0].message)
    assert f"frames {a}-{b}, deviates {s.max_deviation[worst]:.4g}" in message
    assert "min_segment_frames=5: raise the tolerance" in message
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert segment_euclidean(torch.stack([0.01 * t] * 7, -1), tolerance=0.01).num_segments == 1


def test_segmentation_errors_are_the_package_errors_of_their_own_stage():
    from geodesic_transfer.errors import GeodesicTransferError, RetargetingError

    assert issubclass(SegmentationError, GeodesicTransferError)
    assert not issubclass(SegmentationError, RetargetingError)
