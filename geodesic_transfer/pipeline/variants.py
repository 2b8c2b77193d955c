"""Metric variants of an experiment: M only, or M + barrier terms for joint limits,
self-collision and obstacles (paper Eq. 13), each term's barrier from the configuration."""

from __future__ import annotations

from geodesic_transfer.config.variants import VariantConfig
from geodesic_transfer.metrics import (
    JointLimitMetric,
    KineticEnergyMetric,
    Metric,
    TaskSpaceRegionMetric,
    make_barrier,
)

FLOOR = 1e-3  # barrier extension floor (m or rad) used by the solver inside regions


def build_metric(arm, variant: VariantConfig, self_provider=None, obstacle_provider=None) -> Metric:
    """G = M + G_joint + G_self + G_obst for a barrier variant; M for 'kinetic'."""
    kinetic = KineticEnergyMetric(arm)
    metric: Metric = kinetic
    if variant.metric == "kinetic":
        return metric
    assert variant.barrier is not None, "a barrier variant names its barrier (checked when the config loads)"
    relative_to = kinetic if variant.scale == "kinetic" else None
    if variant.joint_limits.enabled:
        barrier = make_barrier(variant.barrier, **variant.barrier_params("joint_limits"))
        metric = metric + JointLimitMetric(arm.lower, arm.upper, barrier, floor=FLOOR, relative_to=relative_to)
    for term, provider in (("self_collision", self_provider), ("obstacles", obstacle_provider)):
        if provider is None or not provider.num_regions or not getattr(variant, term).enabled:
            continue
        barrier = make_barrier(variant.barrier, **variant.barrier_params(term))
        metric = metric + TaskSpaceRegionMetric(
            arm,
            provider,
            barrier,
            direction=variant.direction,
            form=variant.form,
            floor=FLOOR,
            damping=variant.damping,
            aggregation=variant.aggregation,
            temperature=variant.temperature,
            relative_to=relative_to,
        )
    return metric
