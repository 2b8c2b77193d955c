"""Constraints.all_clear: the guard of the interior line search."""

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
