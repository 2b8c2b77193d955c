"""Constraints.all_clear and violation: the guard of the interior line search."""

import torch

from geodesic_transfer.geodesics.constraints import Constraints
from geodesic_transfer.metrics.base import RegionCheck


def test_all_clear_matches_clearance_and_skips_failed_groups():
    calls = []

    def expensive(q):
        calls.append(len(q))
        return 1.0 - q.abs()  # clear while |q| < 1 - margin

    limits = Constraints.joint_limits(torch.tensor([-0.5]), torch.tensor([0.5]))
    constraints = Constraints((RegionCheck("ball", expensive, cost=10.0), limits))
    q = torch.tensor([[[0.0], [0.2]], [[0.0], [0.7]], [[0.0], [0.45]]], dtype=torch.float64)  # (3, 2, 1)
    ok = constraints.all_clear(q, margin=0.1)
    assert ok.tolist() == [True, False, False]
    # the cheap joint-limit check ran first: the expensive one saw only the group left
    assert calls == [2]
    # the same answer as the full clearance
    full = constraints.clearance(q.reshape(-1, 1)).reshape(3, 2).min(-1).values > 0.1
    assert ok.tolist() == full.tolist()


def test_violation_names_the_worst_sample_and_tries_suspects_first():
    """violation() returns per group the sample with the smallest distance of the first
    failing check and its region (or -1); a suspect (sample, check, region) that still fails
    refuses its group after evaluating that one distance; a suspect that passes, or none,
    changes nothing in the answer."""
    calls = []
    limits = Constraints.joint_limits(torch.tensor([-2.0]), torch.tensor([2.0]))
    constraints = Constraints((limits, _two_region_ball(calls)))
    q = torch.tensor([[[0.0], [0.95], [0.2]], [[0.1], [0.0], [0.3]], [[0.99], [0.0], [0.92]]], dtype=torch.float64)
    sample, check, region = constraints.violation(q, margin=0.1)
    assert sample.tolist() == [1, -1, 0] and check.tolist() == [1, -1, 1] and region.tolist() == [0, -1, 0]
    assert calls == [("all", 9)]
    calls.clear()
    # group 0 names its failing distance, group 1 a passing one, group 2 a sample that
    # passes although another fails, and group 0 again, the other region of its sample
    suspects = (torch.tensor([1, 2, 1]), torch.tensor([1, 1, 1]), torch.tensor([0, 0, 0]))
    again = constraints.violation(q, margin=0.1, suspects=suspects)
    assert calls == [("one", 3), ("all", 6)]  # the three suspects, then the two groups left
    assert [t.tolist() for t in again] == [[1, -1, 0], [1, -1, 1], [0, -1, 0]]
    calls.clear()
    other = constraints.violation(q[:1], margin=0.1, suspects=(torch.tensor([1]), torch.tensor([1]), torch.tensor([1])))
    assert calls == [("one", 1), ("all", 3)] and other[0].tolist() == [1]
    calls.clear()
    # suspects of the cheapest check are not tried (it runs on everything first anyway)
    cheap = constraints.violation(
        q, 0.1, suspects=(torch.tensor([1, 1, 1]), torch.tensor([0, 0, 0]), torch.zeros(3).long())
    )
    assert calls == [("all", 9)] and cheap[0].tolist() == [1, -1, 0]
    assert constraints.all_clear(q, margin=0.1).tolist() == [False, True, False]


def test_a_nan_distance_fails_the_guard_in_the_cheapest_check():
    """A non-finite trial sample is refused (as by (d > margin).all()), by the joint limits
    before any expensive check sees it, with or without suspects."""
    calls = []

    def expensive(q):
        calls.append(len(q))
        return 1.0 - q.abs()

    limits = Constraints.joint_limits(torch.tensor([-2.0]), torch.tensor([2.0]))
    constraints = Constraints((RegionCheck("ball", expensive, cost=10.0), limits))
    q = torch.tensor([[[0.0], [float("nan")], [0.95]], [[0.0], [0.1], [0.2]]], dtype=torch.float64)
    for suspects in (None, (torch.tensor([2, -1]), torch.tensor([0, -1]), torch.tensor([0, -1]))):
        calls.clear()
        sample, check, _ = constraints.violation(q, margin=0.1, suspects=suspects)
        assert check[0] in (0, 1) and sample[0] >= 0 and check[1] == -1
        assert constraints.all_clear(q, margin=0.1).tolist() == [False, True]
    calls.clear()
    sample, check, region = constraints.violation(q, margin=0.1)
    assert sample.tolist() == [1, -1] and check.tolist() == [1, -1]  # the joint limits refuse it
    assert region[0] in (0, 1)  # either limit of the NaN joint
    assert calls == [3]  # the expensive check saw only the clear group


def test_suspect_refusals_checks_one_region_of_each_suspect_at_several_configurations():
    """suspect_refusals(q (n, J, d), margin, check (n,), region (n,)): region i of check i at
    q[i, j], one call per check, through its region_distances where it has one (else all its
    distances, then the one asked for); suspects of the cheapest check never refuse
    (violation() does not try them), and the answers agree with violation()'s."""
    calls = []
    limits = Constraints.joint_limits(torch.tensor([-0.5]), torch.tensor([0.5]))
    q = torch.tensor([[[0.95], [0.92], [0.5]], [[0.7], [0.7], [0.7]], [[0.0], [float("nan")], [2.45]]]).double()
    expected = [[True, True, False], [False, False, False], [False, True, True]]
    for ball in (_two_region_ball(calls), _two_region_ball(calls, one_by_one=False)):
        constraints = Constraints((limits, ball))
        calls.clear()
        refused = constraints.suspect_refusals(q, 0.1, torch.tensor([1, 0, 1]), torch.tensor([0, 0, 1]))
        assert refused.tolist() == expected
        assert calls == [("one" if ball.region_distances is not None else "all", 6)]
        # the line search screens a joint-limit suspect too (asked with cheapest=True)
        limit = constraints.suspect_refusals(q, 0.1, torch.tensor([0, 0, 0]), torch.tensor([1, 1, 1]), cheapest=True)
        assert limit.tolist() == [[True, True, True], [True, True, True], [False, True, True]]  # upper limit 0.5
        for j in range(3):  # violation() refuses by the suspect alone exactly where it says so
            suspects = (torch.tensor([j, j]), torch.tensor([1, 1]), torch.tensor([0, 1]))
            sample, check, region = constraints.violation(q[[0, 2]], 0.1, suspects)
            by_suspect = (sample == j) & (check == 1) & (region == suspects[2])
            assert by_suspect.tolist() == refused[[0, 2], j].tolist()


def _two_region_ball(calls: list, one_by_one: bool = True) -> RegionCheck:
    """An expensive check with two regions, |q| < 1 and |q - 0.5| < 2, that logs its calls
    ("all", M) and, with ``one_by_one``, has one-region distances that log ("one", M)."""

    def values(q):
        return torch.cat([1.0 - q.abs(), 2.0 - (q - 0.5).abs()], -1)

    def expensive(q):
        calls.append(("all", len(q)))
        return values(q)

    def one_region(q, regions):
        calls.append(("one", len(q)))
        return values(q).gather(1, regions[:, None])[:, 0]

    return RegionCheck("ball", expensive, cost=10.0, region_distances=one_region if one_by_one else None)


def test_a_new_metric_type_declares_its_own_strict_regions():
    """A metric outside the library's classes names its regions through region_checks; a
    sum gathers them, and the solver refuses an end point inside one (strict) while a soft
    one is left out of the strict checks."""
    import pytest

    from geodesic_transfer.errors import SolverError
    from geodesic_transfer.geodesics.bvp import solve_geodesic
    from geodesic_transfer.geodesics.constraints import constraints_from_metric
    from geodesic_transfer.metrics.base import EuclideanMetric

    class Walled(EuclideanMetric):
        def __init__(self, strict: bool):
            super().__init__(2)
            self.strict = strict

        def region_checks(self, strict_only: bool = False):
            if strict_only and not self.strict:
                return ()
            return (RegionCheck("wall", lambda q: 1.0 - q[:, :1]),)  # x < 1

    metric = EuclideanMetric(2) + Walled(strict=True) + Walled(strict=False)
    assert constraints_from_metric(metric).kinds == ("wall",)
    assert len(constraints_from_metric(metric).checks) == 2
    assert len(constraints_from_metric(metric, strict_only=True).checks) == 1
    with pytest.raises(SolverError, match="goal configuration of problem\\(s\\) \\[0\\] is inside a 'wall' region"):
        solve_geodesic(metric, torch.zeros(2, dtype=torch.float64), torch.tensor([2.0, 0.0], dtype=torch.float64))
