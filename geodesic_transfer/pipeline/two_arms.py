"""Both arms of one transfer checked together: arm-arm capsule distances along the two
executed trajectories at once (``transfer --arm both`` writes this as ``two_arms.json``)."""

from __future__ import annotations

import torch

from geodesic_transfer.collision.pair_evaluator import two_arm_distances

NOTE = (
    "Each arm was solved with the other arm held at its rest configuration; these are the "
    "capsule distances between the two arms along both executed trajectories at once (the "
    "model's self-collision pairs between the arms). A barrier variant's guarantee covers the "
    "regions it was solved with, not these."
)


def two_arm_report(right, left) -> dict:
    """Per variant solved for both arms (ExperimentResults ``right``, ``left``, same instants):
    the percentage of instants with arm-arm contact, the smallest distance (m), the instants."""
    report: dict = {"note": NOTE, "variants": {}}
    for name in [v for v in right.variants if v in left.variants]:  # config order
        a, b = right.variants[name], left.variants[name]
        n = len(a.times)
        if n == 0 or a.times.shape != b.times.shape or not torch.allclose(a.times, b.times):
            # a common prefix would check part of the motion and say nothing of the rest
            report["variants"][name] = {"error": "the two trajectories are not sampled at the same instants"}
            continue
        with torch.no_grad():
            d, _ = two_arm_distances(right.arm, a.q, left.arm, b.q, model=right.collision_model)
        report["variants"][name] = {
            "arm_arm_collision_pct": round(100.0 * float((d.min(-1).values <= 0).double().mean()), 2),
            "arm_arm_min_distance_m": round(float(d.min()), 5),
            "instants": n,
        }
    return report
