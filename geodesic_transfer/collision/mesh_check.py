"""Ground truth for evaluation: the ORIGINAL collision meshes checked with coal.

Given configurations q (T, d) of one arm (the other arm at its own configuration), every
pair of the arm's self-collision pair set (the same pairs the capsule provider uses, unless
``pairs`` says otherwise) and every (moving arm link, obstacle) pair is checked with the
links' original collision meshes as ``coal.BVHModelOBBRSS`` (the triangles of the URDF's
files, in the link frames) and the obstacles as coal primitives:

* ``coal.collide`` gives the collision flag (triangle-triangle / triangle-primitive
  intersection; a mesh entirely inside another mesh without touching its surface is not
  reported: a dense trajectory enters through the surface first);
* ``coal.distance`` gives the distance: exact and > 0 when separated, 0 for intersecting
  meshes (coal reports no penetration depth between two BVH models), and minus the
  penetration depth of the deepest triangle for a mesh against a primitive obstacle.

This is slow (measured on the right arm's 135 pairs with the table, 20 random configurations:
about 200 us per pair and sample with distances, 2.6 us for the collision test alone) and for
evaluation only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from geodesic_transfer.collision.link_meshes import link_mesh_triangles
from geodesic_transfer.collision.obstacles import as_obstacles, base_from_world
from geodesic_transfer.collision.other_arm import other_arm_link_poses
from geodesic_transfer.errors import CollisionModelError


@dataclass(frozen=True)
class MeshCheckResult:
    """Per sample t: ``collision`` (T,) any pair colliding; ``self_collision`` /
    ``obstacle_collision`` (T,) per kind; ``min_distance`` (T,) over all pairs (m; 0 when
    two meshes intersect, negative depth against obstacles); ``self_min_distance``,
    ``obstacle_min_distance`` (T,) (inf when there are no such pairs); ``pair_collision``
    (T, P) and ``pair_distance`` (T, P) per pair in the order of ``pairs``."""

    collision: np.ndarray
    self_collision: np.ndarray
    obstacle_collision: np.ndarray
    min_distance: np.ndarray
    self_min_distance: np.ndarray
    obstacle_min_distance: np.ndarray
    pair_collision: np.ndarray
    pair_distance: np.ndarray
    pairs: tuple[tuple[str, str], ...]

    @property
    def collision_fraction(self) -> float:
        return float(self.collision.mean()) if len(self.collision) else 0.0


def load_coal():
    try:
        import coal
    except ImportError as error:  # pragma: no cover - coal comes with pin
        raise CollisionModelError("the mesh check needs coal: pip install coal") from error
    return coal


def bvh_geometry(coal, parts):
    model = coal.BVHModelOBBRSS()
    n_v = sum(len(v) for v, _ in parts)
    n_f = sum(len(f) for _, f in parts)
    model.beginModel(n_f, n_v)
    offset = 0
    for v, f in parts:
        model.addVertices(np.ascontiguousarray(v, dtype=np.float64))
        model.addTriangles(np.ascontiguousarray(f + offset, dtype=np.int64))
        offset += len(v)
    model.endModel()
    return model


def coal_transform(coal, T: np.ndarray):
    tf = coal.Transform3s()
    tf.setRotation(np.ascontiguousarray(T[:3, :3], dtype=np.float64))
    tf.setTranslation(np.ascontiguousarray(T[:3, 3], dtype=np.float64))
    return tf


def obstacle_geometry(coal, obstacle, T_base_world: np.ndarray):
    """coal geometry and its pose in the base frame."""
    T = np.eye(4)
    if obstacle.kind == "box":
        geom = coal.Box(*[float(s) for s in obstacle.size])
        T[:3, :3] = obstacle.rotation
        T[:3, 3] = obstacle.center
    elif obstacle.kind == "sphere":
        geom = coal.Sphere(float(obstacle.radius))
        T[:3, 3] = obstacle.center
    else:
        d = obstacle.b - obstacle.a
        length = float(np.linalg.norm(d))
        z = d / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        T[:3, :3] = np.stack([x, np.cross(z, x), z], 1)
        T[:3, 3] = 0.5 * (obstacle.a + obstacle.b)
        geom = coal.Capsule(float(obstacle.radius), length)
    return geom, T_base_world @ T


def check_pair(coal, g1, tf1, g2, tf2, creq, dreq, distances: bool) -> tuple[bool, float]:
    """(collide, distance) of two coal geometries at two poses: the distance is <= 0 when they
    collide (coal reports 0 for meshes that intersect); with ``distances=False`` it is 0 for a
    collision and NaN otherwise."""
    hit = bool(coal.collide(g1, tf1, g2, tf2, creq, coal.CollisionResult()))
    if not distances:
        return hit, 0.0 if hit else np.nan
    d = float(coal.distance(g1, tf1, g2, tf2, dreq, coal.DistanceResult()))
    return hit, min(d, 0.0) if hit else d


class MeshPairChecker:
    """coal BVH models of links' original collision meshes, for pairs at explicit poses."""

    def __init__(self, urdf):
        self.coal = load_coal()
        self.urdf = urdf
        self._mesh = {}

    def mesh(self, link: str):
        if link not in self._mesh:
            parts = link_mesh_triangles(self.urdf, link)
            if not parts:
                raise CollisionModelError(f"link '{link}' has no collision mesh to check.")
            self._mesh[link] = bvh_geometry(self.coal, parts)
        return self._mesh[link]

    def check(
        self, link_a: str, link_b: str, T_a: np.ndarray, T_b: np.ndarray, distances: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Collision flags (N,) and distances (N,) of the two links' meshes at poses
        T_a, T_b (N, 4, 4) (any common frame)."""
        coal = self.coal
        ga, gb = self.mesh(link_a), self.mesh(link_b)
        T_a, T_b = np.asarray(T_a, dtype=np.float64), np.asarray(T_b, dtype=np.float64)
        n = len(T_a)
        coll = np.zeros(n, dtype=bool)
        dist = np.full(n, np.nan)
        creq, dreq = coal.CollisionRequest(), coal.DistanceRequest()
        for t in range(n):
            tf_a, tf_b = coal_transform(coal, T_a[t]), coal_transform(coal, T_b[t])
            coll[t], d = check_pair(coal, ga, tf_a, gb, tf_b, creq, dreq, distances)
            if distances:
                dist[t] = d
        return coll, dist


class MeshCollisionChecker:
    """Mesh-level self-collision and obstacle check of one arm (see the module docstring).

    Args:
        arm: the moving arm (RobotArm).
        model: the CollisionModel whose pair set for ``arm.arm`` is checked.
        obstacles: obstacle objects or config mappings (world frame).
        other_arm_q: (d,) configuration of the other arm (default: the arm's frozen values).
        pairs: override the self-collision pairs, a sequence of (link_a, link_b).
    """

    def __init__(self, arm, model, obstacles=(), other_arm_q=None, pairs: Sequence[tuple[str, str]] | None = None):
        coal = load_coal()
        self.arm = arm
        self.coal = coal
        if pairs is None:
            pairs = [(p.link_a, p.link_b) for p in model.self_pairs(arm.arm)]
        self.self_pairs = tuple((str(a), str(b)) for a, b in pairs)
        self.obstacles = as_obstacles(obstacles)
        moving = set(arm.moving_links())
        for a, _ in self.self_pairs:
            if a not in moving:
                raise CollisionModelError(
                    f"pair link_a '{a}' does not move with {arm.name}; link_a must be one of "
                    f"{', '.join(sorted(moving))}"
                )
        self.obstacle_links = tuple(n for n in arm.moving_links() if arm.urdf.links[n].collisions)
        links = sorted({n for p in self.self_pairs for n in p} | set(self.obstacle_links))
        meshes = MeshPairChecker(arm.urdf)
        self._mesh = {link: meshes.mesh(link) for link in links}
        q0 = torch.zeros(1, arm.dof, dtype=torch.float64)
        T0 = arm.link_transforms(q0)[0].numpy()
        self._static = {n: T0[arm.link_index(n)] for n in links if n not in moving}
        if other_arm_q is not None:
            for name, T in other_arm_link_poses(arm, other_arm_q).items():
                if name in self._static:
                    self._static[name] = T.numpy()
        T_bw = base_from_world(arm).numpy()
        self._obstacles = [obstacle_geometry(coal, ob, T_bw) for ob in self.obstacles]
        self.pairs = self.self_pairs + tuple(
            (link, ob.name or f"obstacle[{k}]") for k, ob in enumerate(self.obstacles) for link in self.obstacle_links
        )

    def check(self, q: torch.Tensor, distances: bool = True) -> MeshCheckResult:
        """Check every sample of ``q`` (T, d) (or (d,)); ``distances=False`` skips coal.distance
        (then distances are 0 for colliding pairs and NaN otherwise)."""
        coal = self.coal
        q = self.arm.check_configuration(torch.as_tensor(q, dtype=torch.float64))
        with torch.no_grad():
            T_all = self.arm.link_transforms(q).numpy()
        idx = {n: self.arm.link_index(n) for n in self._mesh}
        n_self = len(self.self_pairs)
        P = len(self.pairs)
        coll = np.zeros((len(q), P), dtype=bool)
        dist = np.full((len(q), P), np.nan)
        creq = coal.CollisionRequest()
        dreq = coal.DistanceRequest()
        for t in range(len(q)):
            tfs: dict[str, object] = {}

            def pose(name, t=t, tfs=tfs):
                if name not in tfs:
                    T = self._static[name] if name in self._static else T_all[t, idx[name]]
                    tfs[name] = coal_transform(coal, T)
                return tfs[name]

            k = 0
            for a, b in self.self_pairs:
                coll[t, k], dist[t, k] = check_pair(
                    coal, self._mesh[a], pose(a), self._mesh[b], pose(b), creq, dreq, distances
                )
                k += 1
            for geom, T in self._obstacles:
                tf_ob = coal_transform(coal, T)
                for link in self.obstacle_links:
                    coll[t, k], dist[t, k] = check_pair(
                        coal, self._mesh[link], pose(link), geom, tf_ob, creq, dreq, distances
                    )
                    k += 1

        def masked_min(block):  # NaN: a pair whose distance was not computed
            if block.shape[1] == 0:
                return np.full(len(q), np.inf)
            return np.where(np.isnan(block), np.inf, block).min(axis=1)

        self_min = masked_min(dist[:, :n_self])
        obst_min = masked_min(dist[:, n_self:])
        self_coll = np.any(coll[:, :n_self], axis=1)
        obst_coll = np.any(coll[:, n_self:], axis=1)
        return MeshCheckResult(
            self_coll | obst_coll,
            self_coll,
            obst_coll,
            np.minimum(self_min, obst_min),
            self_min,
            obst_min,
            coll,
            dist,
            self.pairs,
        )
