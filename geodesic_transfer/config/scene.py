"""The ``scene`` section of an experiment config: end points, obstacles, or a motion to transfer.

A scene is either one geodesic between ``start`` and ``goal`` (each a joint vector or a hand
position solved by IK) or a ``motion`` file transferred segment by segment. Obstacles are
given in the robot's WORLD frame (URDF root link 'world'; ARMAR-6 faces +x).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from geodesic_transfer.collision.obstacles import obstacle_from_config
from geodesic_transfer.config.checks import require
from geodesic_transfer.errors import CollisionModelError, ConfigFileError


@dataclass(frozen=True)
class EndPoint:
    joints: list[float] | None = None  # rad, in the arm's joint order
    hand: list[float] | None = None  # m, world frame, solved by IK

    def validate(self, path: str) -> None:
        require(
            (self.joints is None) != (self.hand is None),
            path,
            "give exactly one of 'joints' (rad) or 'hand' (world position, m).",
        )
        if self.hand is not None:
            require(len(self.hand) == 3, f"{path}.hand", "must be 3 numbers [x, y, z] in m.")
        for key in ("joints", "hand"):
            for i, value in enumerate(getattr(self, key) or []):
                require(math.isfinite(value), f"{path}.{key}[{i}]", "must be a finite number.")


@dataclass(frozen=True)
class ObstacleConfig:
    type: Literal["box", "sphere", "capsule"]
    center: list[float] | None = None
    size: list[float] | None = None
    radius: float | None = None
    a: list[float] | None = None
    b: list[float] | None = None
    rpy: list[float] | None = None  # box orientation (roll, pitch, yaw) in the world, rad
    name: str | None = None

    def to_mapping(self) -> dict:
        """The obstacle as the mapping the collision module parses (unset fields left out)."""
        return {k: v for k, v in vars(self).items() if v is not None}

    def validate(self, path: str) -> None:
        """The obstacle parser's own checks (fields per type, positive sizes, rotations)."""

        try:
            obstacle_from_config(self.to_mapping(), path)
        except CollisionModelError as error:
            raise ConfigFileError(str(error)) from None


@dataclass(frozen=True)
class MotionConfig:
    file: str  # relative to data_dir (or absolute)
    arm: Literal["right", "left"] = "right"
    tolerance: float = 0.15  # segmentation tolerance
    distance: Literal["joint", "riemannian"] = "joint"
    method: Literal["riemannian", "euclidean"] = "riemannian"
    start_frame: int = 0
    end_frame: int | None = None
    repair_nan: bool = False  # interpolate a few NaN frames of the recording (load_motion)

    def validate(self, path: str) -> None:
        require(
            math.isfinite(self.tolerance) and self.tolerance > 0, f"{path}.tolerance", "must be a finite number > 0."
        )
        require(self.start_frame >= 0, f"{path}.start_frame", "must be >= 0.")
        if self.end_frame is not None:
            require(
                self.end_frame > self.start_frame,
                f"{path}.end_frame",
                f"must be > start_frame ({self.start_frame}); the frames [start_frame, end_frame) are used.",
            )


@dataclass(frozen=True)
class SceneConfig:
    start: EndPoint | None = None
    goal: EndPoint | None = None
    motion: MotionConfig | None = None
    duration: float = 2.0  # s, of a single geodesic scene
    obstacles: list[ObstacleConfig] = field(default_factory=list)

    def validate(self, path: str) -> None:
        single = self.start is not None or self.goal is not None
        require(
            single != (self.motion is not None),
            path,
            "give either 'start' and 'goal' (one geodesic) or 'motion' (a transfer).",
        )
        if single:
            require(
                self.start is not None and self.goal is not None,
                path,
                "a single-geodesic scene needs both 'start' and 'goal'.",
            )
        require(
            math.isfinite(self.duration) and self.duration > 0, f"{path}.duration", "must be a finite number > 0 s."
        )
