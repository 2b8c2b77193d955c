"""Self-collision pair set of each arm, derived by sampling the joint spaces.

Candidates
    For the moving arm (the links whose pose depends on its joints: ``arm_t12_*`` ...
    ``arm_t8_*``, ``hand_fixed_*``), every pair (moving arm link, any other collision body):
    the arm against itself (each unordered pair once, ``link_a`` the more distal link), the
    torso, neck and head links, the platform, both clavicles and the other arm's links (the
    other arm held at its own configuration; in the provider it is static). The same is
    done for the other arm; the arm-vs-arm pairs appear in both sets.

Exclusions, in this order
    ``adjacent``
        one link is an ancestor of the other in the URDF tree and the path between them
        crosses at most one non-``fixed`` joint (parent-child, including across fixed
        joints: e.g. ``hand_fixed_r1``-``arm_t8_r1`` (rigidly attached) and
        ``hand_fixed_r1``-``arm_t78_r1`` (one joint, t8)). Siblings on one rigid body
        (e.g. the shoulder ``arm_t12_r1`` and the head, both hanging off the torso) are
        not adjacent: they are classified by sampling.
    ``always_touching``
        capsule/box distance <= 0 at every sampled configuration (min and max recorded);
        such a pair would make every configuration infeasible.
    ``never_close``
        distance > ``margin`` (default 0.05 m) at every sampled configuration (min
        recorded).

Sampling
    ``samples`` (default 20000) configurations with BOTH arms' joints uniform within
    their limits (continuous joints: [-pi, pi]) and the torso height uniform in its range
    [-0.365, 0] m (it moves the platform relative to the torso, the arms' base), from
    ``torch.Generator().manual_seed(seed)``. Distances are those of the fitted capsules and
    boxes (the same primitives the providers use), so "always touching" and "never close"
    are statements about the collision model. The meshes lie inside the model, so a pair
    that is never closer than the margin for the model is never closer for the meshes.

Kept pairs carry their statistics: min and max distance and the fraction of samples at
which the model reports contact (``touching_fraction``); a pair with a large fraction
is one the capsules make infeasible in much of the joint space and is worth a look.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from geodesic_transfer.collision.primitives import Box, Capsule, capsule_box, capsule_capsule
from geodesic_transfer.collision.robot_geometry import (
    BoxShape,
    CapsuleShape,
    CollisionModel,
    CollisionPair,
    ExcludedPair,
)
from geodesic_transfer.errors import CollisionModelError

DEFAULT_SAMPLES = 20000
DEFAULT_SEED = 0
DEFAULT_MARGIN = 0.05


def tree_path(urdf, link_a: str, link_b: str):
    """Joints between two links if one is an ancestor of the other, else None."""
    for lo, hi in ((link_a, link_b), (link_b, link_a)):
        path = []
        for joint in urdf.path_to_root(lo):
            path.append(joint)
            if joint.parent == hi:
                return path
    return None


def are_adjacent(urdf, link_a: str, link_b: str) -> bool:
    """Parent-child in the tree, across fixed joints (at most one non-fixed joint between)."""
    path = tree_path(urdf, link_a, link_b)
    return path is not None and sum(j.type != "fixed" for j in path) <= 1


def candidate_pairs(arm, bodies: Sequence[str]) -> list[tuple[str, str]]:
    """(moving link of ``arm``, other body) pairs, each unordered pair once; for two moving
    links ``link_a`` is the more distal one (later in the chain)."""
    moving = [n for n in arm.moving_links() if n in bodies]
    order = {n: arm.link_anchor[arm.link_index(n)] for n in moving}
    depth = {n: len(arm.urdf.path_to_root(n)) for n in moving}
    pairs = []
    for i, a in enumerate(moving):
        for b in bodies:
            if b == a:
                continue
            if b in order:
                if moving.index(b) < i:
                    continue  # already paired
                if (order[b], depth[b]) > (order[a], depth[a]):
                    pairs.append((b, a))
                    continue
            pairs.append((a, b))
    return pairs


@dataclass(frozen=True)
class PairSamples:
    """min / max distance and touching count of each pair over the samples."""

    pairs: list[tuple[str, str]]
    min_distance: np.ndarray
    max_distance: np.ndarray
    touching: np.ndarray  # number of samples with distance <= 0
    samples: int


def _uniform(arm, n: int, generator: torch.Generator) -> torch.Tensor:
    u = torch.rand(n, arm.dof, generator=generator, dtype=torch.float64)
    return arm.lower + (arm.upper - arm.lower) * u


def _platform_poses(arm, heights: torch.Tensor) -> torch.Tensor:
    """T_torso_platform (N, 4, 4) for torso heights (N,) (prismatic torso joint)."""
    joint = arm.urdf.parent_joint("torso")
    if joint is None or joint.type != "prismatic" or joint.parent != "platform":
        raise CollisionModelError("expected the prismatic joint platform -> torso.")
    T0 = torch.as_tensor(joint.T_parent_joint, dtype=torch.float64)
    axis = torch.as_tensor(joint.axis, dtype=torch.float64)
    T = T0.expand(len(heights), 4, 4).clone()
    T[:, :3, 3] = T0[:3, 3] + (T0[:3, :3] @ axis)[None] * heights[:, None]
    return torch.linalg.inv(T)


def sample_pair_distances(
    arms: dict, model: CollisionModel, pairs: Sequence[tuple[str, str]], *,
    samples: int = DEFAULT_SAMPLES, seed: int = DEFAULT_SEED, chunk: int = 2000,
    torso_range: tuple[float, float] = (-0.365, 0.0),
) -> PairSamples:
    """Distances of ``pairs`` over ``samples`` random configurations of both arms.

    ``arms``: side -> RobotArm (same URDF and base); each link's pose is taken from the arm
    that moves it (static links from any arm; the platform from the sampled torso height).
    """
    g = torch.Generator().manual_seed(seed)
    sides = list(arms)
    qs = {s: _uniform(arms[s], samples, g) for s in sides}
    lo, hi = torso_range
    heights = lo + (hi - lo) * torch.rand(samples, generator=g, dtype=torch.float64)
    ref = arms[sides[0]]
    owner = {}
    for s in sides:
        for n in arms[s].moving_links():
            owner[n] = s
    links = sorted({n for p in pairs for n in p})
    mins = np.full(len(pairs), np.inf)
    maxs = np.full(len(pairs), -np.inf)
    touching = np.zeros(len(pairs), dtype=np.int64)
    cap_pairs = [k for k, (_, b) in enumerate(pairs) if model.body(b).kind == "capsule"]
    box_pairs = [k for k, (_, b) in enumerate(pairs) if model.body(b).kind == "box"]
    for start in range(0, samples, chunk):
        stop = min(start + chunk, samples)
        n = stop - start
        T = {s: arms[s].link_transforms(qs[s][start:stop]) for s in sides}
        poses = {}
        for link in links:
            if link == "platform":
                poses[link] = _platform_poses(ref, heights[start:stop])
            else:
                s = owner.get(link, sides[0])
                poses[link] = T[s][:, arms[s].link_index(link)]
        dist = torch.empty(n, len(pairs), dtype=torch.float64)
        shapes = {link: model.body(link).in_frame(poses[link]) for link in links}
        for group, fn in ((cap_pairs, capsule_capsule), (box_pairs, capsule_box)):
            if not group:
                continue
            A = [shapes[pairs[k][0]] for k in group]
            Bs = [shapes[pairs[k][1]] for k in group]
            ca = Capsule(torch.stack([c.a for c in A], 1), torch.stack([c.b for c in A], 1),
                         torch.stack([c.radius for c in A], 1))
            if fn is capsule_capsule:
                cb = Capsule(torch.stack([c.a for c in Bs], 1), torch.stack([c.b for c in Bs], 1),
                             torch.stack([c.radius for c in Bs], 1))
            else:
                cb = Box(torch.stack([c.center for c in Bs], 1),
                         torch.stack([c.rotation for c in Bs], 1),
                         torch.stack([c.half_size for c in Bs], 1))
            dist[:, group] = fn(ca, cb).distance
        d = dist.numpy()
        mins = np.minimum(mins, d.min(0))
        maxs = np.maximum(maxs, d.max(0))
        touching += (d <= 0).sum(0)
    return PairSamples(list(pairs), mins, maxs, touching, samples)


def classify_pairs(
    urdf, pairs: Sequence[tuple[str, str]], stats: PairSamples, margin: float = DEFAULT_MARGIN
) -> tuple[list[CollisionPair], list[ExcludedPair]]:
    """Split candidates into kept and excluded (adjacent / always_touching / never_close)."""
    index = {p: k for k, p in enumerate(stats.pairs)}
    kept, excluded = [], []
    for a, b in pairs:
        k = index[(a, b)]
        info = {
            "min_distance_m": round(float(stats.min_distance[k]), 6),
            "max_distance_m": round(float(stats.max_distance[k]), 6),
            "touching_fraction": round(float(stats.touching[k]) / stats.samples, 6),
        }
        if are_adjacent(urdf, a, b):
            excluded.append(ExcludedPair(a, b, "adjacent", info))
        elif stats.max_distance[k] <= 0:
            excluded.append(ExcludedPair(a, b, "always_touching", info))
        elif stats.min_distance[k] > margin:
            excluded.append(ExcludedPair(a, b, "never_close", info))
        else:
            kept.append(CollisionPair(a, b, info))
    return kept, excluded


def derive_pair_sets(
    arms: dict, model: CollisionModel, *, samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED, margin: float = DEFAULT_MARGIN, chunk: int = 2000,
) -> tuple[dict, dict, dict]:
    """Kept and excluded pairs per arm side, and the sampling record for the JSON file."""
    bodies = list(model.bodies)
    per_side = {s: candidate_pairs(arms[s], bodies) for s in arms}
    union, seen = [], set()
    for s in arms:
        for p in per_side[s]:
            key = frozenset(p)
            if key not in seen:
                seen.add(key)
                union.append(p)
    stats = sample_pair_distances(arms, model, union, samples=samples, seed=seed, chunk=chunk)
    index = {frozenset(p): k for k, p in enumerate(union)}
    kept, excluded = {}, {}
    for s in arms:
        # statistics are symmetric in the pair; re-key them in this side's orientation
        side_stats = PairSamples(
            per_side[s],
            stats.min_distance[[index[frozenset(p)] for p in per_side[s]]],
            stats.max_distance[[index[frozenset(p)] for p in per_side[s]]],
            stats.touching[[index[frozenset(p)] for p in per_side[s]]],
            samples,
        )
        kept[s], excluded[s] = classify_pairs(arms[s].urdf, per_side[s], side_stats, margin)
    record = {
        "samples": samples,
        "seed": seed,
        "margin_m": margin,
        "sampling": "both arms uniform within joint limits (continuous joints [-pi, pi]), "
                    "torso height uniform in [-0.365, 0] m; torch.Generator().manual_seed(seed)",
        "distance_model": "fitted capsules/boxes (geodesic_transfer.collision.primitives)",
        "adjacency": "ancestor/descendant with at most one non-fixed joint between",
        "candidates": {s: len(per_side[s]) for s in arms},
    }
    return kept, excluded, record


__all__ = [
    "BoxShape",
    "CapsuleShape",
    "PairSamples",
    "are_adjacent",
    "candidate_pairs",
    "classify_pairs",
    "derive_pair_sets",
    "sample_pair_distances",
]
