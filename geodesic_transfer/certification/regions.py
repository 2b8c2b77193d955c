"""What certification checks: every non-adjacent body pair and every (link, obstacle) pair.

The metric's self-collision model keeps some pairs and excludes others (``adjacent``,
``always_touching``, ``never_close``, ``mesh_never_close``: see
:mod:`~geodesic_transfer.collision_fitting.pairs`). Excluded from the metric is not excluded
from the check: here every pair but the adjacent ones is a region with a ROLE (the reason,
or ``kept`` / ``obstacle``). Which roles can fail a certificate depends on the geometry:

* ``capsule``: kept, never_close and obstacle pairs (the model's own statement is that a
  never_close pair stays apart; a contact refutes it). always_touching and mesh_never_close
  pairs overlap in the capsule model by construction: they are reported, not failed;
* ``mesh``: every pair but the always_touching ones whose meshes touched in the pair
  sampling (the model file's ``mesh_touching_fraction`` > 0: parts that are in contact by
  design, e.g. the shoulder against the neck).

Distances: ``model_distances`` are the capsule/box distances (a compound body: the minimum
over its parts); in the mesh geometry ``exact`` is the coal distance of the URDF collision
meshes (0 when they intersect, minus the depth against a primitive obstacle). A model body
encloses its mesh when every mesh vertex lies in the (convex) capsule or box; for a region
whose two bodies both do (``lower_bound``), the model distance is a lower bound of the mesh
distance, so it may prove a mesh clearance without coal. In the mesh geometry a compound body
(ARMAR-6's platform: boxes that enclose its surface only together) is replaced, for this
lower bound, by the box around its mesh vertices, which encloses the mesh as a convex body.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import torch

from geodesic_transfer.certification.reach import mesh_extent, pair_reach, shape_extent
from geodesic_transfer.collision.link_meshes import link_mesh_triangles
from geodesic_transfer.collision.mesh_check import (
    MeshPairChecker,
    check_pair,
    coal_transform,
    load_coal,
    obstacle_geometry,
)
from geodesic_transfer.collision.obstacles import as_obstacles, base_from_world
from geodesic_transfer.collision.other_arm import link_transforms_with_other_arm
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider
from geodesic_transfer.collision.robot_geometry import BoxShape, CollisionPair, CompoundShape
from geodesic_transfer.errors import CollisionModelError

GEOMETRIES = ("capsule", "mesh")
CONTAIN_TOLERANCE = 1e-7  # m: a mesh vertex this far outside its model body still counts as inside


def failing_roles(geometry: str) -> tuple[str, ...]:
    if geometry not in GEOMETRIES:
        raise CollisionModelError(f"geometry '{geometry}' is unknown; choose one of: {', '.join(GEOMETRIES)}")
    if geometry == "capsule":
        return ("kept", "never_close", "obstacle")
    return ("kept", "never_close", "mesh_never_close", "always_touching", "obstacle")


@dataclass(frozen=True)
class Regions:
    """R regions: ``kinds`` / ``names`` / ``roles`` (R,) each; ``checked`` (R,) bool (can fail
    the certificate); ``reach`` (R, d) (m per rad, :func:`~...reach.pair_reach`);
    ``model_distances`` q (n, d) -> (n, R) (m); ``exact`` (q (m, d), regions (m,)) -> (m,) the
    mesh distances, None in the capsule geometry (the model distances are exact there);
    ``lower_bound`` (R,) bool: the model distance bounds the exact one from below."""

    geometry: str
    kinds: tuple[str, ...]
    names: tuple[str, ...]
    roles: tuple[str, ...]
    checked: np.ndarray
    reach: np.ndarray
    model_distances: Callable[[torch.Tensor], torch.Tensor]
    exact: Callable[[torch.Tensor, torch.Tensor], np.ndarray] | None
    lower_bound: np.ndarray

    def __len__(self) -> int:
        return len(self.names)


def all_pairs_model(model, side: str):
    """``model`` with the pair set of arm ``side`` replaced by every non-adjacent pair (each
    pair's ``stats['role']``: kept or its exclusion reason)."""
    kept = tuple(CollisionPair(p.link_a, p.link_b, {**p.stats, "role": "kept"}) for p in model.self_pairs(side))
    excluded = tuple(
        CollisionPair(p.link_a, p.link_b, {**p.stats, "role": p.reason})
        for p in model.excluded_pairs(side)
        if p.reason != "adjacent"
    )
    return replace(model, pairs={**model.pairs, side: kept + excluded})


def _encloses(shape, parts) -> bool:
    """Whether a capsule or box body encloses every vertex of a link's meshes (a compound body
    is not trusted: its boxes enclose the surface only together)."""
    if isinstance(shape, CompoundShape) or not parts:
        return False
    points = np.concatenate([v for v, _ in parts])
    return bool((shape.outside_distance(points) <= CONTAIN_TOLERANCE).all())


def vertex_box(link: str, parts) -> BoxShape | None:
    """The axis-aligned box (link frame) around every vertex of a link's meshes: a convex body
    that encloses them (None without meshes)."""
    if not parts:
        return None
    points = np.concatenate([v for v, _ in parts])
    lo, hi = points.min(0), points.max(0)
    return BoxShape(link, 0.5 * (lo + hi), np.eye(3), 0.5 * (hi - lo) + 1e-9)


def build_regions(arm, model, obstacles=(), other_arm_q=None, geometry: str = "capsule") -> Regions:
    """The regions of arm ``arm`` (:class:`Regions`), obstacles in the world frame."""
    roles_failing = failing_roles(geometry)
    full = all_pairs_model(model, arm.arm)
    meshes = {}
    if geometry == "mesh":  # a compound body's lower bound: the box around its mesh vertices
        meshes = {n: link_mesh_triangles(arm.urdf, n) for n in full.bodies}
        boxes = {n: vertex_box(n, meshes[n]) for n, b in full.bodies.items() if isinstance(b, CompoundShape)}
        full = replace(full, bodies={**full.bodies, **{n: b for n, b in boxes.items() if b is not None}})
    self_provider = SelfCollisionProvider(arm, full, other_arm_q=other_arm_q)
    obstacles = as_obstacles(obstacles)
    obstacle_provider = ObstacleProvider(arm, model, obstacles)
    # one region per pair: the provider's columns (one per part of a compound body) grouped
    names, kinds, roles, pairs, column_region = [], [], [], [], []
    for p in self_provider.pairs:
        name = f"{p.link_a}|{p.link_b}"
        if name not in names:
            names.append(name)
            kinds.append("self")
            roles.append(p.stats["role"])
            pairs.append((p.link_a, p.link_b, p.stats))
        column_region.append(names.index(name))
    for link, o in zip(obstacle_provider.region_links, obstacle_provider.region_obstacles, strict=True):
        names.append(f"{link}|{obstacles[o].name or f'obstacle[{o}]'}")
        kinds.append("obstacle")
        roles.append("obstacle")
        pairs.append((link, None, {"obstacle": o}))
        column_region.append(len(names) - 1)
    R = len(names)
    owner = torch.tensor(column_region, dtype=torch.long)

    def model_distances(q: torch.Tensor) -> torch.Tensor:
        q = torch.as_tensor(q, dtype=torch.float64).reshape(-1, arm.dof)
        with torch.no_grad():
            cols = torch.cat([self_provider.signed_distances(q), obstacle_provider.signed_distances(q)], 1)
        out = torch.full((len(q), R), torch.inf, dtype=torch.float64)
        return out.scatter_reduce_(1, owner.expand_as(cols), cols, reduce="amin")

    links = sorted({a for a, _, _ in pairs} | {b for _, b, _ in pairs if b is not None})
    extents = {n: max(shape_extent(model.body(n)), shape_extent(full.body(n))) for n in links}
    checked = np.array([r in roles_failing for r in roles])
    exact = None
    lower = np.ones(R, dtype=bool)
    if geometry == "mesh":
        encloses = {n: _encloses(full.body(n), meshes[n]) for n in links}
        extents = {n: max(extents[n], mesh_extent(meshes[n])) for n in links}
        lower = np.array([encloses[a] and (b is None or encloses[b]) for a, b, _ in pairs])
        checked &= np.array(
            [
                not (r == "always_touching" and s.get("mesh_touching_fraction", 1.0) > 0)
                for r, (_, _, s) in zip(roles, pairs, strict=True)
            ]
        )
        exact = MeshDistances(arm, obstacles, other_arm_q, pairs).distances_of
    reach = np.stack([pair_reach(arm, a, b, extents) for a, b, _ in pairs]) if R else np.zeros((0, arm.dof))
    return Regions(geometry, tuple(kinds), tuple(names), tuple(roles), checked, reach, model_distances, exact, lower)


class MeshDistances:
    """coal distances of the URDF collision meshes for regions (link_a, link_b or None, info)."""

    def __init__(self, arm, obstacles, other_arm_q, pairs):
        self.coal = load_coal()
        self.arm = arm
        self.other_arm_q = other_arm_q
        self.pairs = pairs
        checker = MeshPairChecker(arm.urdf)
        self.mesh = {n: checker.mesh(n) for p in pairs for n in p[:2] if n is not None}
        T_bw = base_from_world(arm).numpy()
        self.obstacles = [obstacle_geometry(self.coal, ob, T_bw) for ob in obstacles]
        self.evaluations = 0

    def distances_of(self, q: torch.Tensor, regions: torch.Tensor) -> np.ndarray:
        """The mesh distance (m,) of region ``regions[i]`` at configuration ``q[i]`` (m)."""
        coal = self.coal
        q = torch.as_tensor(q, dtype=torch.float64).reshape(-1, self.arm.dof)
        which = np.asarray(regions).reshape(-1)
        T = link_transforms_with_other_arm(self.arm, q, self.other_arm_q).numpy()
        out = np.empty(len(q))
        creq, dreq = coal.CollisionRequest(), coal.DistanceRequest()
        for i, r in enumerate(which.tolist()):
            a, b, info = self.pairs[r]
            tf_a = coal_transform(coal, T[i, self.arm.link_index(a)])
            if b is None:
                geom, T_ob = self.obstacles[info["obstacle"]]
                g2, tf2 = geom, coal_transform(coal, T_ob)
            else:
                g2, tf2 = self.mesh[b], coal_transform(coal, T[i, self.arm.link_index(b)])
            out[i] = check_pair(coal, self.mesh[a], tf_a, g2, tf2, creq, dreq, True)[1]
        self.evaluations += len(which)
        return out
