"""Constraints.all_clear and violation: the guard of the interior line search."""

import torch

from geodesic_transfer.geodesics.constraints import Check, Constraints


def test_all_clear_matches_clearance_and_skips_failed_groups():
    calls = []

    def expensive(q):
        calls.append(len(q))
        return 1.0 - q.abs()  # clear while |q| < 1 - margin

    limits = Constraints.joint_limits(torch.tensor([-0.5]), torch.tensor([0.5]))
    constraints = Constraints((Check("ball", expensive, cost=10.0), limits))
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
    failing check (or -1); a suspect (sample, check) that still fails refuses its group
    after evaluating that one configuration; a suspect that passes, or none, changes
    nothing in the answer."""
    calls = []

    def expensive(q):
        calls.append(len(q))
        return 1.0 - q.abs()

    limits = Constraints.joint_limits(torch.tensor([-2.0]), torch.tensor([2.0]))
    constraints = Constraints((limits, Check("ball", expensive, cost=10.0)))
    q = torch.tensor([[[0.0], [0.95], [0.2]], [[0.1], [0.0], [0.3]], [[0.99], [0.0], [0.92]]], dtype=torch.float64)
    sample, check = constraints.violation(q, margin=0.1)
    assert sample.tolist() == [1, -1, 0] and check.tolist() == [1, -1, 1]
    assert calls == [9]
    calls.clear()
    # group 0 names its failing sample, group 1 a passing one, group 2 a sample that passes
    # although another fails
    suspects = (torch.tensor([1, 2, 1]), torch.tensor([1, 1, 1]))
    again = constraints.violation(q, margin=0.1, suspects=suspects)
    assert calls == [3, 6]  # the three suspects, then the two groups they did not refuse
    assert again[0].tolist() == [1, -1, 0] and again[1].tolist() == [1, -1, 1]
    calls.clear()
    # suspects of the cheapest check are not tried (it runs on everything first anyway)
    cheap = constraints.violation(q, margin=0.1, suspects=(torch.tensor([1, 1, 1]), torch.tensor([0, 0, 0])))
    assert calls == [9] and cheap[0].tolist() == [1, -1, 0]
    assert constraints.all_clear(q, margin=0.1).tolist() == [False, True, False]


def test_a_nan_distance_fails_the_guard_in_the_cheapest_check():
    """A non-finite trial sample is refused (as by (d > margin).all()), by the joint limits
    before any expensive check sees it, with or without suspects."""
    calls = []

    def expensive(q):
        calls.append(len(q))
        return 1.0 - q.abs()

    limits = Constraints.joint_limits(torch.tensor([-2.0]), torch.tensor([2.0]))
    constraints = Constraints((Check("ball", expensive, cost=10.0), limits))
    q = torch.tensor([[[0.0], [float("nan")], [0.95]], [[0.0], [0.1], [0.2]]], dtype=torch.float64)
    for suspects in (None, (torch.tensor([2, -1]), torch.tensor([0, -1]))):
        calls.clear()
        sample, check = constraints.violation(q, margin=0.1, suspects=suspects)
        assert check[0] in (0, 1) and sample[0] >= 0 and check[1] == -1
        assert constraints.all_clear(q, margin=0.1).tolist() == [False, True]
    calls.clear()
    sample, check = constraints.violation(q, margin=0.1)
    assert sample.tolist() == [1, -1] and check.tolist() == [1, -1]  # the joint limits refuse it
    assert calls == [3]  # the expensive check saw only the clear group


def test_suspect_refusals_checks_each_suspect_at_several_configurations():
    """suspect_refusals(q (n, J, d), margin, check (n,)): suspect i's check at q[i, j], in
    one call per check; suspects of the cheapest check never refuse (violation() does not
    try them), and the answers agree with violation()'s for the same suspects."""
    calls = []

    def expensive(q):
        calls.append(len(q))
        return 1.0 - q.abs()

    limits = Constraints.joint_limits(torch.tensor([-0.5]), torch.tensor([0.5]))
    constraints = Constraints((limits, Check("ball", expensive, cost=10.0)))
    q = torch.tensor([[[0.95], [0.92], [0.5]], [[0.7], [0.7], [0.7]], [[0.0], [float("nan")], [0.99]]])
    refused = constraints.suspect_refusals(q.double(), 0.1, torch.tensor([1, 0, 1]))
    assert refused.tolist() == [[True, True, False], [False, False, False], [False, True, True]]
    assert calls == [6]  # suspects 0 and 2 at their three configurations each
    for j in range(3):  # violation() refuses by the suspect alone exactly where it says so
        calls.clear()
        sample, check = constraints.violation(q[[0, 2]].double(), 0.1, (torch.tensor([j, j]), torch.tensor([1, 1])))
        by_suspect = (sample == j) & (check == 1)
        assert by_suspect.tolist() == refused[[0, 2], j].tolist()
