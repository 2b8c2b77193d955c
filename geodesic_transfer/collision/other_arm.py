"""The robot's other arm, held at one configuration while this arm moves: where the collision
providers, the mesh check, the recordings and the run files place its links."""

from __future__ import annotations

import functools

import torch

from geodesic_transfer.errors import CollisionModelError
from geodesic_transfer.robot.registry import ROBOTS, load_robot

F64 = torch.float64


def other_arm(arm):
    """The robot's other arm (same URDF, base and torso height) from the registry."""
    spec = ROBOTS.get(arm.robot)
    sides = [s for s in (spec.arms if spec else ()) if s != arm.arm]
    if len(sides) != 1:
        raise CollisionModelError(
            f"{arm.name}: cannot tell the other arm (robot '{arm.robot}' has arms "
            f"{', '.join(spec.arms) if spec else 'unknown'})."
        )
    assert spec is not None  # len(sides) == 1
    torso = None
    if spec.torso is not None and spec.torso.joint in arm.frozen_values:
        torso = arm.frozen_values[spec.torso.joint]
    return _loaded(arm.robot, sides[0], torso)


@functools.lru_cache(maxsize=16)
def _loaded(robot: str, side: str, torso_height: float | None):
    """One loaded arm per robot, side and torso height: the certificate and the recordings
    place the held arm at every batch of samples, which must not parse its URDF each time."""
    return load_robot(robot, side, torso_height=torso_height)


def first_beyond_limits(arm, q) -> int | None:
    """The first joint of one configuration q (d,) of ``arm`` outside [lower, upper]; None if
    every joint is within its limits (at a limit is within)."""
    q = torch.as_tensor(q, dtype=F64).reshape(-1)
    beyond = torch.nonzero((q < arm.lower) | (q > arm.upper)).flatten().tolist()
    return beyond[0] if beyond else None


def other_arm_link_poses(arm, other_arm_q) -> dict[str, torch.Tensor]:
    """``T_base_link`` (4, 4) of the other arm's moving links at ``other_arm_q`` (d,)."""
    other = other_arm(arm)
    q = torch.as_tensor(other_arm_q, dtype=F64)
    if q.dim() != 1:
        raise CollisionModelError(f"other_arm_q must be one configuration ({other.dof},), got shape {tuple(q.shape)}")
    q = other.check_configuration(q, "other_arm_q")
    j = first_beyond_limits(other, q)
    if j is not None:
        values = q.reshape(-1)
        raise CollisionModelError(
            f"other_arm_q[{j}] = {float(values[j])!r} is outside the limits [{float(other.lower[j])!r}, "
            f"{float(other.upper[j])!r}] of {other.joint_names[j]}; give a configuration within them."
        )
    with torch.no_grad():
        T = other.link_transforms(q)[0]
    return {n: T[other.link_index(n)] for n in other.moving_links()}


def link_transforms_with_other_arm(arm, q: torch.Tensor, other_arm_q=None) -> torch.Tensor:
    """``T_base_link`` (B, L, 4, 4) of all links of ``arm`` at q (B, d), with the other arm's
    moving links at ``other_arm_q`` (d,) instead of the arm's frozen values, as the
    collision providers place them (None: the frozen values)."""
    with torch.no_grad():
        T = arm.link_transforms(q).clone()
        if other_arm_q is not None:
            for name, T_other in other_arm_link_poses(arm, other_arm_q).items():
                if name in arm.link_names:
                    T[:, arm.link_index(name)] = T_other.to(T)
    return T
