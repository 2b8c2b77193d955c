"""geodesic-transfer: human motion to humanoid robot motion as collision-safe geodesics.

The public API (``from geodesic_transfer import ...``; every name of ``__all__``):

* robots: :func:`load_robot` -> :class:`RobotArm` (kinematics in the arm's base frame;
  ``arm.to_world`` / ``arm.from_world`` map points (..., 3) and poses (..., 4, 4) to and from
  the world frame, the URDF root link, in which obstacles are given);
* metrics: :class:`KineticEnergyMetric` M(q), the barrier terms :class:`JointLimitMetric`,
  :class:`TaskSpaceRegionMetric` (collision regions of a distance provider),
  :class:`ConfigurationSpaceBall`, :class:`ConfigurationSpaceHalfSpace`, their barriers
  (:func:`make_barrier`, :class:`InverseBarrier`, ...); metrics add: ``M + G_joint + G_obst``;
* obstacles (world frame): :class:`BoxObstacle`, :class:`SphereObstacle`,
  :class:`CapsuleObstacle`, and the distance providers :class:`ObstacleProvider`,
  :class:`SelfCollisionProvider`;
* geodesics: :func:`solve_geodesic` (B problems (B, d) at once) with :class:`SolverSettings`
  -> :class:`GeodesicSolution`;
* motions and runs: :func:`load_motion`, :func:`transfer_motion` (one MMM motion to robot
  trajectories, written to a run directory), :func:`load_experiment` and
  :func:`run_experiment` (an experiment YAML, run without writing);
* errors: :class:`GeodesicTransferError` and one subclass per stage.

Names other than the errors are imported on first use, so ``import geodesic_transfer``
stays light (no torch, Rerun or Ray until a name needs them).

Stages, in pipeline order: ``motion`` (KIT/MMM loading), ``human`` (MMM arm model),
``segmentation``, ``retarget`` (key poses, IK), ``metrics`` (kinetic-energy and
region-avoiding metrics), ``geodesics`` (spline and ODE solvers), ``evaluation`` and
``visualization``; ``robot`` and ``collision`` are the shared ground.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from geodesic_transfer.errors import (
    CollisionModelError,
    ConfigFileError,
    ConfigurationError,
    GeodesicTransferError,
    MetricError,
    MotionError,
    RecordingError,
    RetargetingError,
    RobotModelError,
    RunDirectoryError,
    SolverError,
    TimingError,
)

__version__ = "0.1.0"

_LAZY = {
    "load_robot": "geodesic_transfer.robot.registry",
    "RobotArm": "geodesic_transfer.robot.model",
    "Metric": "geodesic_transfer.metrics.base",
    "KineticEnergyMetric": "geodesic_transfer.metrics.kinetic",
    "JointLimitMetric": "geodesic_transfer.metrics.joint_limits",
    "TaskSpaceRegionMetric": "geodesic_transfer.metrics.task_space",
    "RegionAvoidingMetric": "geodesic_transfer.metrics.regions",
    "ConfigurationSpaceBall": "geodesic_transfer.metrics.regions",
    "ConfigurationSpaceHalfSpace": "geodesic_transfer.metrics.regions",
    "Barrier": "geodesic_transfer.metrics.barrier_base",
    "CompactBarrier": "geodesic_transfer.metrics.barriers",
    "ExponentialBarrier": "geodesic_transfer.metrics.barriers",
    "InverseBarrier": "geodesic_transfer.metrics.barriers",
    "InversePowerBarrier": "geodesic_transfer.metrics.barriers",
    "LogarithmicBarrier": "geodesic_transfer.metrics.barriers",
    "make_barrier": "geodesic_transfer.metrics.barriers",
    "BoxObstacle": "geodesic_transfer.collision",
    "SphereObstacle": "geodesic_transfer.collision",
    "CapsuleObstacle": "geodesic_transfer.collision",
    "ObstacleProvider": "geodesic_transfer.collision",
    "SelfCollisionProvider": "geodesic_transfer.collision",
    "solve_geodesic": "geodesic_transfer.geodesics.bvp",
    "SolverSettings": "geodesic_transfer.geodesics.bvp",
    "GeodesicSolution": "geodesic_transfer.geodesics.bvp",
    "load_motion": "geodesic_transfer.motion",
    "transfer_motion": "geodesic_transfer.api",
    "load_experiment": "geodesic_transfer.config.loading",
    "run_experiment": "geodesic_transfer.pipeline.experiment",
}

__all__ = [  # the lazy names of _LAZY, the errors and the version
    "load_robot",
    "RobotArm",
    "Metric",
    "KineticEnergyMetric",
    "JointLimitMetric",
    "TaskSpaceRegionMetric",
    "RegionAvoidingMetric",
    "ConfigurationSpaceBall",
    "ConfigurationSpaceHalfSpace",
    "Barrier",
    "CompactBarrier",
    "ExponentialBarrier",
    "InverseBarrier",
    "InversePowerBarrier",
    "LogarithmicBarrier",
    "make_barrier",
    "BoxObstacle",
    "SphereObstacle",
    "CapsuleObstacle",
    "ObstacleProvider",
    "SelfCollisionProvider",
    "solve_geodesic",
    "SolverSettings",
    "GeodesicSolution",
    "load_motion",
    "transfer_motion",
    "load_experiment",
    "run_experiment",
    "CollisionModelError",
    "ConfigFileError",
    "ConfigurationError",
    "GeodesicTransferError",
    "MetricError",
    "MotionError",
    "RecordingError",
    "RetargetingError",
    "RobotModelError",
    "RunDirectoryError",
    "SolverError",
    "TimingError",
    "__version__",
]


def __getattr__(name: str) -> Any:
    """The public names outside ``errors``, imported from their modules on first access."""
    if name not in _LAZY:
        raise AttributeError(f"module 'geodesic_transfer' has no attribute '{name}'")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # the names as type checkers and IDEs see them
    from geodesic_transfer.api import transfer_motion
    from geodesic_transfer.collision import (
        BoxObstacle,
        CapsuleObstacle,
        ObstacleProvider,
        SelfCollisionProvider,
        SphereObstacle,
    )
    from geodesic_transfer.config.loading import load_experiment
    from geodesic_transfer.geodesics.bvp import GeodesicSolution, SolverSettings, solve_geodesic
    from geodesic_transfer.metrics.barrier_base import Barrier
    from geodesic_transfer.metrics.barriers import (
        CompactBarrier,
        ExponentialBarrier,
        InverseBarrier,
        InversePowerBarrier,
        LogarithmicBarrier,
        make_barrier,
    )
    from geodesic_transfer.metrics.base import Metric
    from geodesic_transfer.metrics.joint_limits import JointLimitMetric
    from geodesic_transfer.metrics.kinetic import KineticEnergyMetric
    from geodesic_transfer.metrics.regions import (
        ConfigurationSpaceBall,
        ConfigurationSpaceHalfSpace,
        RegionAvoidingMetric,
    )
    from geodesic_transfer.metrics.task_space import TaskSpaceRegionMetric
    from geodesic_transfer.motion import load_motion
    from geodesic_transfer.pipeline.experiment import run_experiment
    from geodesic_transfer.robot.model import RobotArm
    from geodesic_transfer.robot.registry import load_robot
