"""Riemannian metrics on joint space: kinetic energy M(q) and region-avoiding barrier terms."""

from geodesic_transfer.metrics.barrier_base import Barrier
from geodesic_transfer.metrics.barriers import (
    BARRIER_KINDS,
    CompactBarrier,
    ExponentialBarrier,
    InverseBarrier,
    InversePowerBarrier,
    LogarithmicBarrier,
    make_barrier,
)
from geodesic_transfer.metrics.base import EuclideanMetric, FunctionMetric, Metric, SumMetric
from geodesic_transfer.metrics.joint_limits import JointLimitMetric
from geodesic_transfer.metrics.kinetic import KineticEnergyMetric
from geodesic_transfer.metrics.regions import ConfigurationSpaceBall, RegionAvoidingMetric
from geodesic_transfer.metrics.task_space import (
    DistanceProvider,
    RegionDistances,
    TaskSpaceRegionMetric,
)

__all__ = [
    "BARRIER_KINDS",
    "Barrier",
    "CompactBarrier",
    "ConfigurationSpaceBall",
    "DistanceProvider",
    "EuclideanMetric",
    "ExponentialBarrier",
    "FunctionMetric",
    "InverseBarrier",
    "InversePowerBarrier",
    "JointLimitMetric",
    "KineticEnergyMetric",
    "LogarithmicBarrier",
    "Metric",
    "RegionAvoidingMetric",
    "RegionDistances",
    "SumMetric",
    "TaskSpaceRegionMetric",
    "make_barrier",
]
