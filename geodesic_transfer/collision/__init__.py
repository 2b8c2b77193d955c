"""Collision geometry: batched, differentiable signed distances between primitives."""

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

__all__ = [
    "Box",
    "Capsule",
    "DistanceResult",
    "HalfSpace",
    "Sphere",
    "capsule_box",
    "capsule_capsule",
    "capsule_halfspace",
    "capsule_sphere",
]
