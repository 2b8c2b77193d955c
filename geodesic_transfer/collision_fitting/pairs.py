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
    ``mesh_never_close``
        only for pairs whose relative pose depends on at most ``mesh_max_joints``
        (default 2) sampled coordinates (:func:`pair_dofs`: the joints between two links
        of one arm, or the joints moving an arm link against a torso-fixed body, plus the
        torso height for the platform), so the samples cover that space densely (20000
        uniform samples: about 140 per dimension): the capsule model comes within the
        margin, but the ORIGINAL meshes
        (coal, :mod:`~geodesic_transfer.collision.mesh_check`) are never closer than
        ``mesh_margin`` (default 0.02 m) at any of those samples. This removes contacts
        that exist only because a capsule over-approximates its mesh, e.g. the hand
        capsule against the forearm capsule across the two wrist joints (the joint
        limits keep the meshes about 5 cm apart, the capsules overlap in about 20 % of
        the wrist range), or the shoulder capsule that stays 4-5 cm from the neck for
        every value of the first joint. Pairs depending on more coordinates are never
        excluded this way (sampling cannot show that a rare contact is impossible).

    Pairs excluded as ``always_touching`` are also checked on the meshes (fraction of
    samples in mesh contact, min mesh distance) so that the record shows where the
    capsule model cannot represent a real contact (e.g. upper arm against shoulder).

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

from geodesic_transfer.collision.mesh_check import MeshPairChecker
from geodesic_transfer.collision.primitives import Box, Capsule, capsule_box, capsule_capsule
from geodesic_transfer.collision.robot_geometry import (
    CapsuleShape,
    CollisionModel,
    CollisionPair,
    ExcludedPair,
    body_parts,
)
from geodesic_transfer.errors import CollisionModelError
from geodesic_transfer.robot.entry import TorsoSpec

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
    joints = joints_between(urdf, link_a, link_b)
    return joints is not None and joints <= 1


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
class Samples:
    """Sampled configurations: ``q`` side -> (N, d) and torso heights (N,)."""

    q: dict
    heights: torch.Tensor

    def __len__(self) -> int:
        return len(self.heights)


def sample_configurations(
    arms: dict,
    samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED,
    torso_range: tuple[float, float] = (0.0, 0.0),
) -> Samples:
    """Both arms uniform within their limits, torso height uniform in ``torso_range`` (drawn
    after the arms' joints whether or not the robot has a torso joint)."""
    g = torch.Generator().manual_seed(seed)
    qs = {}
    for side, arm in arms.items():
        u = torch.rand(samples, arm.dof, generator=g, dtype=torch.float64)
        qs[side] = arm.lower + (arm.upper - arm.lower) * u
    lo, hi = torso_range
    heights = lo + (hi - lo) * torch.rand(samples, generator=g, dtype=torch.float64)
    return Samples(qs, heights)


def torso_parent(arm, torso: TorsoSpec | None) -> str | None:
    """The link below the prismatic torso joint (ARMAR-6: the platform), whose pose in the
    arms' base frame follows the sampled torso height; None without a torso joint."""
    if torso is None:
        return None
    joint = arm.urdf.joints.get(torso.joint)
    if joint is None or joint.type != "prismatic" or joint.child != arm.base_link:
        raise CollisionModelError(
            f"the torso joint '{torso.joint}' must be a prismatic joint whose child is the arms' base "
            f"'{arm.base_link}'."
        )
    return joint.parent


def _platform_poses(arm, heights: torch.Tensor, torso: TorsoSpec) -> torch.Tensor:
    """T_base_parent (N, 4, 4) of the link below the torso joint for torso heights (N,)."""
    joint = arm.urdf.joints[torso.joint]
    T0 = torch.as_tensor(joint.T_parent_joint, dtype=torch.float64)
    axis = torch.as_tensor(joint.axis, dtype=torch.float64)
    T = T0.expand(len(heights), 4, 4).clone()
    T[:, :3, 3] = T0[:3, 3] + (T0[:3, :3] @ axis)[None] * heights[:, None]
    return torch.linalg.inv(T)


def link_poses(
    arms: dict, links, samples: Samples, index: slice | torch.Tensor, torso: TorsoSpec | None = None
) -> dict:
    """T_base_link (n, 4, 4) of ``links`` at the samples ``index``: each link from the arm
    that moves it, static links from the first arm, the link below the torso joint (ARMAR-6's
    platform) from the torso height."""
    sides = list(arms)
    owner = {n: s for s in sides for n in arms[s].moving_links()}
    T = {s: arms[s].link_transforms(samples.q[s][index]) for s in sides}
    below = torso_parent(arms[sides[0]], torso)
    out = {}
    for link in links:
        if link == below:
            assert torso is not None  # below is None without a torso joint
            out[link] = _platform_poses(arms[sides[0]], samples.heights[index], torso)
        else:
            s = owner.get(link, sides[0])
            out[link] = T[s][:, arms[s].link_index(link)]
    return out


def pair_distance_matrix(
    arms: dict,
    model: CollisionModel,
    pairs: Sequence[tuple[str, str]],
    samples: Samples,
    chunk: int = 2000,
    torso: TorsoSpec | None = None,
) -> torch.Tensor:
    """Model (capsule/box) distances (N, P) of ``pairs`` at every sample (compound bodies:
    the minimum over their parts)."""
    links = sorted({n for p in pairs for n in p})
    # one column per (pair, part of link_b)
    columns = [(k, part) for k, (_, b) in enumerate(pairs) for part in body_parts(model.body(b))]
    cap = [c for c, (_, part) in enumerate(columns) if part.kind == "capsule"]
    box = [c for c, (_, part) in enumerate(columns) if part.kind == "box"]
    owner = torch.tensor([k for k, _ in columns], dtype=torch.long)
    out = torch.full((len(samples), len(pairs)), torch.inf, dtype=torch.float64)
    robot: dict[str, CapsuleShape] = {}
    for link, _ in pairs:
        body = model.body(link)
        assert isinstance(body, CapsuleShape)  # link_a moves with an arm: a capsule
        robot[link] = body
    with torch.no_grad():
        for start in range(0, len(samples), chunk):
            index = slice(start, min(start + chunk, len(samples)))
            poses = link_poses(arms, links, samples, index, torso)
            cols = torch.empty(poses[links[0]].shape[0], len(columns), dtype=torch.float64)
            for group in (cap, box):
                if not group:
                    continue
                A = [robot[pairs[columns[c][0]][0]].in_frame(poses[pairs[columns[c][0]][0]]) for c in group]
                O = [columns[c][1].in_frame(poses[pairs[columns[c][0]][1]]) for c in group]
                ca = Capsule(
                    torch.stack([c.a for c in A], 1),
                    torch.stack([c.b for c in A], 1),
                    torch.stack([c.radius for c in A], 1),
                )
                if group is cap:
                    oc = [o for o in O if isinstance(o, Capsule)]  # all of them: the capsule parts
                    res = capsule_capsule(
                        ca,
                        Capsule(
                            torch.stack([c.a for c in oc], 1),
                            torch.stack([c.b for c in oc], 1),
                            torch.stack([c.radius for c in oc], 1),
                        ),
                    )
                else:
                    ob = [o for o in O if isinstance(o, Box)]  # all of them: the box parts
                    res = capsule_box(
                        ca,
                        Box(
                            torch.stack([c.center for c in ob], 1),
                            torch.stack([c.rotation for c in ob], 1),
                            torch.stack([c.half_size for c in ob], 1),
                        ),
                    )
                cols[:, group] = res.distance
            out[index].scatter_reduce_(1, owner.expand_as(cols), cols, reduce="amin")  # a view: in place
    return out


def mesh_pair_statistics(
    arms: dict,
    pair: tuple[str, str],
    samples: Samples,
    index: torch.Tensor,
    checker=None,
    torso: TorsoSpec | None = None,
) -> dict:
    """Mesh contact fraction and min mesh distance of ``pair`` over the samples ``index``."""
    checker = checker or MeshPairChecker(next(iter(arms.values())).urdf)
    if len(index) == 0:
        return {"mesh_samples": 0}
    poses = link_poses(arms, pair, samples, index, torso)
    coll, dist = checker.check(pair[0], pair[1], poses[pair[0]].numpy(), poses[pair[1]].numpy())
    return {
        "mesh_samples": int(len(index)),
        "mesh_touching_fraction": round(float(coll.mean()), 6),
        "mesh_min_distance_m": round(float(np.nanmin(dist)), 6),
    }


def joints_between(urdf, link_a: str, link_b: str) -> int | None:
    """Number of non-fixed joints between two links on one branch (None if not)."""
    path = tree_path(urdf, link_a, link_b)
    return None if path is None else sum(j.type != "fixed" for j in path)


def pair_dofs(arms: dict, side: str, link_a: str, link_b: str, torso: TorsoSpec | None = None) -> int | None:
    """Number of sampled coordinates the relative pose of (link_a of arm ``side``, link_b)
    depends on: joints between two links of that arm; joints from the base to link_a for a
    torso-fixed body (+1 for the platform, which moves with the torso height); None when
    link_b moves with the other arm."""
    arm = arms[side]
    moving = set(arm.moving_links())
    if link_b in moving:
        return joints_between(arm.urdf, link_a, link_b)
    if any(link_b in other.moving_links() for s, other in arms.items() if s != side):
        return None
    n = arm.link_anchor[arm.link_index(link_a)] + 1
    return n + (1 if link_b == torso_parent(arm, torso) else 0)


def classify_pairs(
    arms: dict,
    side: str,
    pairs: Sequence[tuple[str, str]],
    dist: torch.Tensor,
    samples: Samples,
    *,
    margin: float = DEFAULT_MARGIN,
    mesh_margin: float | None = 0.02,
    mesh_max_joints: int = 2,
    checker=None,
    torso: TorsoSpec | None = None,
) -> tuple[list[CollisionPair], list[ExcludedPair]]:
    """Split ``pairs`` (columns of ``dist`` (N, P)) into kept and excluded pairs of arm
    ``side`` (reasons: adjacent, always_touching, never_close, mesh_never_close;
    ``mesh_margin=None`` skips the mesh stages)."""
    arm = arms[side]
    urdf = arm.urdf
    kept, excluded = [], []
    d = dist.numpy()
    for k, (a, b) in enumerate(pairs):
        col = d[:, k]
        info = {
            "min_distance_m": round(float(col.min()), 6),
            "max_distance_m": round(float(col.max()), 6),
            "touching_fraction": round(float((col <= 0).mean()), 6),
        }
        if are_adjacent(urdf, a, b):
            excluded.append(ExcludedPair(a, b, "adjacent", info))
        elif col.max() <= 0:
            if mesh_margin is not None:
                info.update(mesh_pair_statistics(arms, (a, b), samples, torch.arange(len(col)), checker, torso))
            excluded.append(ExcludedPair(a, b, "always_touching", info))
        elif col.min() > margin:
            excluded.append(ExcludedPair(a, b, "never_close", info))
        else:
            n_dofs = pair_dofs(arms, side, a, b, torso)
            if mesh_margin is not None and n_dofs is not None and n_dofs <= mesh_max_joints:
                close = torch.nonzero(torch.as_tensor(col <= margin)).reshape(-1)
                stats = mesh_pair_statistics(arms, (a, b), samples, close, checker, torso)
                info.update(stats)
                if stats["mesh_min_distance_m"] > mesh_margin:
                    excluded.append(ExcludedPair(a, b, "mesh_never_close", info))
                    continue
            kept.append(CollisionPair(a, b, info))
    return kept, excluded


def derive_pair_sets(
    arms: dict,
    model: CollisionModel,
    *,
    samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED,
    margin: float = DEFAULT_MARGIN,
    mesh_margin: float | None = 0.02,
    mesh_max_joints: int = 2,
    chunk: int = 2000,
    progress=None,
    torso: TorsoSpec | None = None,
) -> tuple[dict, dict, dict]:
    """Kept and excluded pairs per arm side, and the sampling record for the JSON file."""
    say = progress or (lambda msg: None)
    bodies = list(model.bodies)
    per_side = {s: candidate_pairs(arms[s], bodies) for s in arms}
    union: list[tuple[str, str]] = []
    seen: dict[frozenset[str], int] = {}
    for s in arms:
        for p in per_side[s]:
            if frozenset(p) not in seen:
                seen[frozenset(p)] = len(union)
                union.append(p)
    drawn = sample_configurations(arms, samples, seed, torso.range if torso is not None else (0.0, 0.0))
    say(f"  {len(union)} distinct candidate pairs x {samples} samples (capsule model)")
    dist = pair_distance_matrix(arms, model, union, drawn, chunk, torso)
    checker = None
    if mesh_margin is not None:
        checker = MeshPairChecker(next(iter(arms.values())).urdf)
    kept, excluded = {}, {}
    for s in arms:
        say(f"  classifying {len(per_side[s])} candidates of the {s} arm")
        cols = [seen[frozenset(p)] for p in per_side[s]]
        kept[s], excluded[s] = classify_pairs(
            arms,
            s,
            per_side[s],
            dist[:, cols],
            drawn,
            margin=margin,
            mesh_margin=mesh_margin,
            mesh_max_joints=mesh_max_joints,
            checker=checker,
            torso=torso,
        )
    sampled = "both arms uniform within joint limits (continuous joints [-pi, pi])"
    if torso is not None:
        sampled += f", torso height uniform in [{torso.range[0]}, {torso.range[1]:g}] m"
    elif len(arms) == 1:
        sampled = "the arm uniform within its joint limits"
    record = {
        "samples": samples,
        "seed": seed,
        "margin_m": margin,
        "mesh_margin_m": mesh_margin,
        "mesh_max_joints": mesh_max_joints,
        "mesh_rule": "mesh_never_close only for pairs depending on <= mesh_max_joints sampled coordinates (pair_dofs)",
        "sampling": f"{sampled}; torch.Generator().manual_seed(seed)",
        "distance_model": "fitted capsules/boxes (geodesic_transfer.collision.primitives)",
        "mesh_check": "coal BVHModelOBBRSS of the original collision meshes",
        "adjacency": "ancestor/descendant with at most one non-fixed joint between",
        "candidates": {s: len(per_side[s]) for s in arms},
    }
    return kept, excluded, record


__all__ = [
    "Samples",
    "are_adjacent",
    "candidate_pairs",
    "classify_pairs",
    "derive_pair_sets",
    "joints_between",
    "link_poses",
    "mesh_pair_statistics",
    "pair_distance_matrix",
    "pair_dofs",
    "sample_configurations",
]
