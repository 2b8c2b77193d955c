"""Exceptions of geodesic-transfer: one base class, one per stage.

Every message says what was wrong, what is allowed, and how to fix it.
"""

from __future__ import annotations

# exit codes of every command: bad input (a refused config or file) vs a solver failure
EXIT_OK, EXIT_BAD_INPUT, EXIT_SOLVER_FAILURE = 0, 2, 3
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT, as shells report it)


class GeodesicTransferError(Exception):
    """Base class of every error raised on purpose by geodesic-transfer."""


class RobotModelError(GeodesicTransferError):
    """A robot model could not be built: unknown name, bad URDF, bad link or joint name.

    ``argument`` names the :func:`~geodesic_transfer.robot.registry.load_robot` argument at
    fault ("arm", "limits", "torso_height"), where one is; None for the file's own faults."""

    def __init__(self, message: str, argument: str | None = None):
        super().__init__(message)
        self.argument = argument


class ConfigurationError(GeodesicTransferError, ValueError):
    """A joint configuration (tensor) has the wrong shape, dtype or non-finite values."""


class MetricError(GeodesicTransferError):
    """A Riemannian metric was built or evaluated with invalid parameters."""


class CollisionModelError(GeodesicTransferError):
    """Collision geometry or an obstacle is invalid, or the collision data file is malformed."""


class SolverError(GeodesicTransferError):
    """A geodesic solve got invalid input or broke down (NaN/inf, infeasible end points)."""


class MotionError(GeodesicTransferError):
    """A human motion file could not be loaded or is inconsistent."""


class RetargetingError(GeodesicTransferError):
    """Key-pose mapping or inverse kinematics got invalid input."""


class SegmentationError(GeodesicTransferError):
    """Motion segmentation got invalid settings or a motion it cannot segment."""


class ConfigFileError(GeodesicTransferError):
    """An experiment YAML file has an unknown key, a wrong type or an impossible value."""


class RecordingError(GeodesicTransferError):
    """A Rerun recording is missing, not a Rerun file, or from an incompatible version."""


class RunDirectoryError(GeodesicTransferError):
    """A run's output directory lacks its config.yaml or the trajectory that was asked for."""


class TimingError(GeodesicTransferError):
    """Limits for retiming a path are missing or invalid (<= 0, NaN, wrong length)."""
