"""Collision geometry: batched, differentiable signed distances between primitives, the
fitted ARMAR-6 collision model (capsules/boxes per link, self-collision pair sets), distance
providers for the region metrics, obstacles, and the mesh ground truth (coal)."""

from geodesic_transfer.collision.mesh_check import MeshCollisionChecker  # coal is imported on first use
from geodesic_transfer.collision.obstacles import (
    BoxObstacle,
    CapsuleObstacle,
    SphereObstacle,
    base_from_world,
    obstacles_from_config,
    table,
)
from geodesic_transfer.collision.primitives import (
    Box,
    Capsule,
    DistanceResult,
    HalfSpace,
    Sphere,
    capsule_box,
    capsule_capsule,
    capsule_halfspace,
    capsule_sphere,
)
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider
from geodesic_transfer.collision.robot_geometry import (
    BoxShape,
    CapsuleShape,
    CollisionModel,
    CollisionPair,
    CompoundShape,
    ExcludedPair,
    default_model_path,
    load_collision_model,
    save_collision_model,
)

__all__ = [
    "Box",
    "BoxObstacle",
    "BoxShape",
    "Capsule",
    "CapsuleObstacle",
    "CapsuleShape",
    "CollisionModel",
    "CollisionPair",
    "CompoundShape",
    "DistanceResult",
    "ExcludedPair",
    "HalfSpace",
    "MeshCollisionChecker",
    "ObstacleProvider",
    "SelfCollisionProvider",
    "Sphere",
    "SphereObstacle",
    "base_from_world",
    "capsule_box",
    "capsule_capsule",
    "capsule_halfspace",
    "capsule_sphere",
    "default_model_path",
    "load_collision_model",
    "obstacles_from_config",
    "save_collision_model",
    "table",
]
