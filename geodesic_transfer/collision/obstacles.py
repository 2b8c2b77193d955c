"""Obstacles in the robot's world frame, and their conversion to the arm's base frame.

The world frame is the URDF root link (``world`` for ARMAR-6: z up, the robot faces +x,
its right arm on the -y side; the platform stands on z = 0). The arms' base frame
(``torso``) is rotated by the platform joint's yaw of -pi/2 and lifted by the torso joint,
so every obstacle is mapped by the static ``T_base_world``
(:func:`base_from_world`, from the arm's ``link_transforms`` of the root link) before the
distance primitives see it.

Config entries (YAML/JSON lists of mappings, lengths in metres, angles in radians)::

    {type: box, center: [x, y, z], size: [sx, sy, sz], rpy: [r, p, y]}   # full edge lengths
    {type: sphere, center: [x, y, z], radius: r}
    {type: capsule, a: [x, y, z], b: [x, y, z], radius: r}

``rpy`` (URDF convention R = Rz(y) Ry(p) Rx(r)) or ``rotation`` (3x3 rows) is optional for
boxes; ``name`` is optional for all. Errors name the entry and field, e.g.
``obstacles[2].size: must be 3 positive numbers (m), got [1, 0, 1]``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
import torch

from geodesic_transfer.collision.primitives import Box, Capsule, Sphere
from geodesic_transfer.errors import CollisionModelError
from geodesic_transfer.rotations import rpy_matrices

OBSTACLE_TYPES = ("box", "sphere", "capsule")


def _real(v) -> bool:
    """A real number (numpy scalars included), not a bool."""
    return isinstance(v, numbers.Real) and not isinstance(v, bool | np.bool_)


def _numbers(where: str, value, n: int, positive: bool = False) -> np.ndarray:
    what = f"{n} positive numbers (m)" if positive else f"{n} finite numbers"
    if isinstance(value, np.ndarray | torch.Tensor):
        value = np.asarray(value, dtype=np.float64).reshape(-1).tolist()
    ok = isinstance(value, list | tuple) and len(value) == n and all(_real(v) and math.isfinite(v) for v in value)
    if ok and positive:
        ok = all(v > 0 for v in value)
    if not ok:
        raise CollisionModelError(f"{where}: must be {what}, got {value!r}")
    return np.asarray(value, dtype=np.float64)


def _positive(where: str, value) -> float:
    if isinstance(value, np.ndarray | torch.Tensor) and np.asarray(value).size == 1:
        value = float(np.asarray(value))
    ok = _real(value) and math.isfinite(value)
    if not ok or value <= 0:
        raise CollisionModelError(f"{where}: must be a positive number (m), got {value!r}")
    return float(value)


def _rotation(where: str, value) -> np.ndarray:
    if value is None:
        return np.eye(3)
    R = np.asarray(value, dtype=np.float64) if not isinstance(value, list) else None
    if R is None:
        if len(value) != 3:
            raise CollisionModelError(f"{where}: must be a 3x3 rotation matrix (3 rows)")
        R = np.stack([_numbers(f"{where}[{i}]", row, 3) for i, row in enumerate(value)])
    if R.shape != (3, 3) or not np.isfinite(R).all():
        raise CollisionModelError(f"{where}: must be a 3x3 rotation matrix, got shape {R.shape}")
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) <= 0:
        raise CollisionModelError(f"{where}: must be a proper rotation matrix (R^T R = I within 1e-6, det +1)")
    return R


def _name(where: str, name) -> str | None:
    if name is not None and not isinstance(name, str):
        raise CollisionModelError(f"{where}: must be a string, got {name!r}")
    return name


def _homogeneous(T: torch.Tensor | np.ndarray) -> torch.Tensor:
    T = torch.as_tensor(T, dtype=torch.float64)
    if T.shape != (4, 4):
        raise CollisionModelError(f"T_base_world must be a (4, 4) transform, got {tuple(T.shape)}")
    return T


@dataclass(frozen=True, init=False)
class BoxObstacle:
    """Box with full edge lengths ``size`` around ``center``, axes ``rotation`` (world frame)."""

    center: np.ndarray
    size: np.ndarray
    rotation: np.ndarray
    name: str | None
    kind = "box"

    def __init__(self, center, size, rotation=None, name=None, *, where: str = "BoxObstacle"):
        object.__setattr__(self, "center", _numbers(f"{where}.center", center, 3))
        object.__setattr__(self, "size", _numbers(f"{where}.size", size, 3, positive=True))
        object.__setattr__(self, "rotation", _rotation(f"{where}.rotation", rotation))
        object.__setattr__(self, "name", _name(f"{where}.name", name))

    def primitive(self, T_base_world) -> Box:
        """The box in the base frame (``T_base_world`` (4, 4))."""
        T = _homogeneous(T_base_world)
        R, p = T[:3, :3], T[:3, 3]
        c = torch.as_tensor(self.center, dtype=torch.float64)
        return Box(
            R @ c + p,
            R @ torch.as_tensor(self.rotation, dtype=torch.float64),
            torch.as_tensor(self.size / 2.0, dtype=torch.float64),
        )

    def to_config(self) -> dict:
        out = {"type": "box", "center": self.center.tolist(), "size": self.size.tolist()}
        if not np.allclose(self.rotation, np.eye(3)):
            out["rotation"] = self.rotation.tolist()
        if self.name:
            out["name"] = self.name
        return out


@dataclass(frozen=True, init=False)
class SphereObstacle:
    center: np.ndarray
    radius: float
    name: str | None
    kind = "sphere"

    def __init__(self, center, radius, name=None, *, where: str = "SphereObstacle"):
        object.__setattr__(self, "center", _numbers(f"{where}.center", center, 3))
        object.__setattr__(self, "radius", _positive(f"{where}.radius", radius))
        object.__setattr__(self, "name", _name(f"{where}.name", name))

    def primitive(self, T_base_world) -> Sphere:
        T = _homogeneous(T_base_world)
        c = torch.as_tensor(self.center, dtype=torch.float64)
        return Sphere(T[:3, :3] @ c + T[:3, 3], torch.tensor(self.radius, dtype=torch.float64))

    def to_config(self) -> dict:
        out = {"type": "sphere", "center": self.center.tolist(), "radius": self.radius}
        if self.name:
            out["name"] = self.name
        return out


@dataclass(frozen=True, init=False)
class CapsuleObstacle:
    a: np.ndarray
    b: np.ndarray
    radius: float
    name: str | None
    kind = "capsule"

    def __init__(self, a, b, radius, name=None, *, where: str = "CapsuleObstacle"):
        object.__setattr__(self, "a", _numbers(f"{where}.a", a, 3))
        object.__setattr__(self, "b", _numbers(f"{where}.b", b, 3))
        object.__setattr__(self, "radius", _positive(f"{where}.radius", radius))
        object.__setattr__(self, "name", _name(f"{where}.name", name))
        if not np.linalg.norm(self.b - self.a) > 1e-10:
            raise CollisionModelError(
                f"{where}.b: equals a (a zero-length capsule); give a and b apart, or use "
                "{type: sphere, center, radius} for a ball."
            )

    def primitive(self, T_base_world) -> Capsule:
        T = _homogeneous(T_base_world)
        R, p = T[:3, :3], T[:3, 3]
        a = torch.as_tensor(self.a, dtype=torch.float64)
        b = torch.as_tensor(self.b, dtype=torch.float64)
        return Capsule(R @ a + p, R @ b + p, torch.tensor(self.radius, dtype=torch.float64))

    def to_config(self) -> dict:
        out = {"type": "capsule", "a": self.a.tolist(), "b": self.b.tolist(), "radius": self.radius}
        if self.name:
            out["name"] = self.name
        return out


Obstacle = BoxObstacle | SphereObstacle | CapsuleObstacle

_FIELDS = {
    "box": ({"type", "center", "size"}, {"rpy", "rotation", "name"}),
    "sphere": ({"type", "center", "radius"}, {"name"}),
    "capsule": ({"type", "a", "b", "radius"}, {"name"}),
}


def obstacle_from_config(item: Mapping, where: str = "obstacle") -> Obstacle:
    """One obstacle from a mapping (see the module docstring)."""
    if not isinstance(item, Mapping):
        raise CollisionModelError(
            f"{where}: must be a mapping with a 'type' ({', '.join(OBSTACLE_TYPES)}), got {type(item).__name__}"
        )
    kind = item.get("type")
    if kind not in OBSTACLE_TYPES:
        raise CollisionModelError(
            f"{where}.type: unknown obstacle type {kind!r}; valid types are {', '.join(OBSTACLE_TYPES)}"
        )
    required, optional = _FIELDS[kind]
    for key in sorted(required - set(item)):
        raise CollisionModelError(
            f"{where}.{key}: is missing (a {kind} needs {', '.join(sorted(required - {'type'}))})"
        )
    for key in sorted(set(item) - required - optional):
        raise CollisionModelError(
            f"{where}.{key}: unknown field for a {kind}; allowed are {', '.join(sorted(required | optional))}"
        )
    name = item.get("name")
    if kind == "box":
        if "rpy" in item and "rotation" in item:
            raise CollisionModelError(f"{where}.rpy: give either rpy or rotation, not both")
        rotation = item.get("rotation")
        if "rpy" in item:
            rotation = rpy_matrices(_numbers(f"{where}.rpy", item["rpy"], 3))
        return BoxObstacle(item["center"], item["size"], rotation, name, where=where)
    if kind == "sphere":
        return SphereObstacle(item["center"], item["radius"], name, where=where)
    return CapsuleObstacle(item["a"], item["b"], item["radius"], name, where=where)


def obstacles_from_config(items: Iterable[Mapping] | None, where: str = "obstacles") -> list:
    """Obstacles from a list of mappings; errors name ``obstacles[i].field``."""
    if items is None:
        return []
    if isinstance(items, Mapping | str) or not isinstance(items, Iterable):
        raise CollisionModelError(f"{where}: must be a list of obstacle mappings")
    return [obstacle_from_config(item, f"{where}[{i}]") for i, item in enumerate(items)]


def as_obstacles(obstacles) -> list:
    """Accept obstacle objects, config mappings, or a mix; returns obstacle objects."""
    if isinstance(obstacles, BoxObstacle | SphereObstacle | CapsuleObstacle | Mapping):
        raise CollisionModelError(
            f"obstacles must be a list of obstacles; got one {type(obstacles).__name__}: pass [obstacle]."
        )
    out = []
    for i, ob in enumerate(obstacles or []):
        if isinstance(ob, BoxObstacle | SphereObstacle | CapsuleObstacle):
            out.append(ob)
        else:
            out.append(obstacle_from_config(ob, f"obstacles[{i}]"))
    return out


def drawing_shapes(obstacles) -> dict[str, list]:
    """Obstacles (objects or config mappings) in the form the figures and the recording draw:
    ``boxes`` (center, half_size, rotation), ``spheres`` (center, radius), ``capsules``
    (a, b, radius), world frame, numpy."""
    out: dict[str, list] = {"boxes": [], "spheres": [], "capsules": []}
    for ob in as_obstacles(obstacles):
        if ob.kind == "box":
            out["boxes"].append((ob.center, ob.size / 2, ob.rotation))
        elif ob.kind == "sphere":
            out["spheres"].append((ob.center, ob.radius))
        else:
            out["capsules"].append((ob.a, ob.b, ob.radius))
    return out


def base_from_world(arm) -> torch.Tensor:
    """Static ``T_base_world`` (4, 4) of an arm: the pose of the URDF root link in its base."""
    q0 = torch.zeros(1, arm.dof, dtype=torch.float64)
    root = arm.urdf.root_link
    return arm.link_transforms(q0)[0, arm.link_index(root)]


def table(center=(0.7, 0.0, 0.8), size=(0.3, 1.0, 0.04), name: str = "table") -> BoxObstacle:
    """A table top in front of the robot (world frame): by default x in [0.55, 0.85] m (the
    platform's front face is at x = 0.49 m), y in [-0.5, 0.5] m, top surface at z = 0.82 m."""
    return BoxObstacle(center, size, name=name)
