"""Frames and poses of a kinematic chain: the joint frames and link poses it returns, and the
homogeneous-transform helpers they are built and used with (plain torch, autograd-safe)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import torch

from geodesic_transfer.errors import RobotModelError


@dataclass(frozen=True)
class JointFrames:
    """Arm joint frames in the base frame: rotations (B, d, 3, 3), origins (B, d, 3), axes (B, d, 3)."""

    rotation: torch.Tensor
    origin: torch.Tensor
    axis: torch.Tensor


class LinkPoses(Mapping):
    """Poses ``T_base_link`` of all links, (B, 4, 4) each; ``stacked`` is (B, L, 4, 4)."""

    def __init__(self, names: tuple[str, ...], stacked: torch.Tensor):
        self.names = names
        self.stacked = stacked
        self._index = {n: i for i, n in enumerate(names)}

    def __getitem__(self, name: str) -> torch.Tensor:
        if name not in self._index:
            raise RobotModelError(f"unknown link '{name}'; links are: {', '.join(self.names)}")
        return self.stacked[..., self._index[name], :, :]

    def __iter__(self):
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)


def transform_points(T: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """Points x (..., 3) mapped by the homogeneous transform T (4, 4): R x + p."""
    return x @ T[:3, :3].T + T[:3, 3]


def homogeneous(R: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
    """Stack rotation (..., 3, 3) and translation (..., 3) into (..., 4, 4), autograd-safe."""
    top = torch.cat([R, p[..., None]], dim=-1)
    bottom = torch.zeros_like(top[..., :1, :])
    bottom[..., 0, 3] = 1.0
    return torch.cat([top, bottom], dim=-2)
