"""The scene of a run: what every variant's solve and its scores share.

A :class:`Scene` carries the robot arm, the key configurations the geodesics join (a start
and a goal, or a motion's key poses) with their times, hand targets, sampling rate and the
human reference (the scaled hand path of a motion), the obstacles and the distance providers
of the regions, the mesh checker and the motion file it came from. The pipeline builds it
once per run (``pipeline/experiment.py``); the variants (``run_variant``) and the scores
(``evaluation/scores.py``) only read it.

At run time it imports nothing of the package, so every stage may take a Scene: the types of
the arm, the providers and the mesh checker are named for type checkers only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import torch

if TYPE_CHECKING:
    from geodesic_transfer.collision.mesh_check import MeshCollisionChecker
    from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider
    from geodesic_transfer.robot.model import RobotArm


@dataclass(frozen=True)
class KeyConfigurations:
    """Robot configurations at the key poses ``q`` (G+1, d), their times (G+1,) s from 0, the
    hand targets (G+1, 3) in the base frame (None where none was given), the sampling rate
    (Hz) of the executed trajectory, the scaled human hand path (T, 3) in the base frame at
    ``reference_times`` (T,) s (None without a motion) and the stages' products (``info``:
    the motion, its segmentation, key poses and IK solutions, for recordings)."""

    q: torch.Tensor
    times: torch.Tensor
    hand_targets: torch.Tensor | None
    rate: float
    hand_reference: torch.Tensor | None = None
    reference_times: torch.Tensor | None = None
    info: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Scene:
    """What every variant of a run shares.

    ``arm``: the robot arm (a RobotArm); ``keys``: its :class:`KeyConfigurations` (None: a
    trajectory scored on its path alone, without key poses or a human reference);
    ``obstacles``: world-frame obstacle mappings; ``self_provider`` / ``obstacle_provider``:
    the distance providers of the self-collision and obstacle regions (None for arms without
    a collision model, or without obstacles); ``mesh_checker``: the mesh collision check
    (None without ``evaluation.mesh_check``), run on every ``mesh_stride``-th sample;
    ``motion_path``: the motion file the keys were retargeted from (None for a start and goal).
    """

    arm: RobotArm
    keys: KeyConfigurations | None = None
    obstacles: list[dict] = field(default_factory=list)
    self_provider: SelfCollisionProvider | None = None
    obstacle_provider: ObstacleProvider | None = None
    mesh_checker: MeshCollisionChecker | None = None
    mesh_stride: int = 5
    motion_path: Path | None = None

    @property
    def providers(self) -> tuple[SelfCollisionProvider | None, ObstacleProvider | None]:
        """The distance providers (self, obstacles); either may be None."""
        return self.self_provider, self.obstacle_provider

    @property
    def key_configurations(self) -> KeyConfigurations:
        """``keys``, for the stages that need key poses (a scene of a path alone has none)."""
        if self.keys is None:
            raise AttributeError("this scene has no key configurations (a trajectory scored on its path alone)")
        return self.keys

    @property
    def num_geodesics(self) -> int:
        """G: one geodesic between each pair of consecutive key configurations."""
        return len(self.key_configurations.q) - 1

    @property
    def duration(self) -> float:
        """The human timing's duration in s (the last key time)."""
        return float(self.key_configurations.times[-1])

    @property
    def rate(self) -> float:
        """The sampling rate (Hz) of the executed trajectory."""
        return self.key_configurations.rate


__all__ = ["KeyConfigurations", "Scene"]
