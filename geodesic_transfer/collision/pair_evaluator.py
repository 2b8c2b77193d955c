"""The evaluator of (robot capsule, other body) regions of the distance providers and of two
arms against each other: regions grouped by primitive type, each group one call of a
region-major kernel of :mod:`~geodesic_transfer.collision.kernels`."""

from __future__ import annotations

import torch

from geodesic_transfer.collision.bodies import ArmCapsules
from geodesic_transfer.collision.kernels import (
    capsule_box_regions,
    capsule_capsule_regions,
    capsule_sphere_regions,
    signed_permutation,
)
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.errors import CollisionModelError

F64 = torch.float64


class PairEvaluator:
    """Evaluates regions (robot capsule k_a, other body), grouped by primitive type.

    Other bodies: ``("moving", k)`` another capsule of the same ArmCapsules, or a static
    base-frame primitive ``("capsule"|"box"|"sphere", primitive)``. Outputs come in the
    group order ``order`` (indices into ``regions``): moving capsules, static capsules,
    axis-aligned boxes, other boxes, spheres.
    """

    # boxes whose rotation is a signed permutation (axis-aligned) and the others are two
    # groups: each kernel call takes one path for all its boxes, so a box's distance does not
    # depend on which other boxes are evaluated with it (shared or alone: the same bits)
    KINDS = ("moving", "capsule", "box", "sphere")  # of the other bodies given
    GROUPS = ("moving", "capsule", "box", "tilted_box", "sphere")
    BOX_GROUPS = ("box", "tilted_box")

    def __init__(self, capsules: ArmCapsules, regions):
        self.capsules = capsules
        groups: dict[str, list] = {g: [] for g in self.GROUPS}
        for r, (ka, (kind, other)) in enumerate(regions):
            if kind not in self.KINDS:  # pragma: no cover - internal
                raise CollisionModelError(f"unknown body kind {kind}")
            if kind == "box" and signed_permutation(other.rotation.to(F64).reshape(1, 3, 3)) is None:
                kind = "tilted_box"
            groups[kind].append((r, ka, other))
        self.order = [r for g in self.GROUPS for r, _, _ in groups[g]]
        self.counts = {g: len(groups[g]) for g in self.GROUPS}
        lt = lambda v: torch.tensor(v, dtype=torch.long)  # noqa: E731
        col = lambda v: torch.as_tensor(v, dtype=F64).reshape(-1, 1)  # noqa: E731
        self.k_a = lt([regions[r][0] for r in self.order])
        self.idx = {g: lt([ka for _, ka, _ in groups[g]]) for g in self.GROUPS}
        rad, len2 = capsules.radius, capsules.len2
        self.r_a = {g: col(rad[self.idx[g]]) for g in self.GROUPS}
        self.len2_a = {g: col(len2[self.idx[g]]) for g in self.GROUPS}
        mv = lt([other for _, _, other in groups["moving"]])
        self.k_b_moving = mv
        self.r_b_moving, self.len2_b_moving = col(rad[mv]), col(len2[mv])
        caps = [other for _, _, other in groups["capsule"]]
        if caps:
            sa = torch.stack([c.a.to(F64).reshape(3) for c in caps], 1)
            sb = torch.stack([c.b.to(F64).reshape(3) for c in caps], 1)
            self.cap_a, self.cap_d = sa[..., None], (sb - sa)[..., None]  # (3, S, 1)
            self.cap_r = col(torch.stack([c.radius.to(F64).reshape(()) for c in caps]))
            self.cap_len2 = col((sb - sa).pow(2).sum(0))
            if bool((self.cap_len2 <= 1e-20).any()):
                raise CollisionModelError(
                    "a static or obstacle capsule has zero length; model it as a sphere "
                    "(SphereObstacle) or give it a length > 1e-10 m."
                )
        self.boxes = {}  # group -> (center (3, S, 1), rotation (S, 3, 3), half (3, S, 1), signed)
        for g in self.BOX_GROUPS:
            boxes = [other for _, _, other in groups[g]]
            if boxes:
                rot = torch.stack([b.rotation.to(F64).reshape(3, 3) for b in boxes])
                self.boxes[g] = (
                    torch.stack([b.center.to(F64).reshape(3) for b in boxes], 1)[..., None],
                    rot,
                    torch.stack([b.half_size.to(F64).expand(3) for b in boxes], 1)[..., None],
                    signed_permutation(rot) if g == "box" else None,
                )
        spheres = [other for _, _, other in groups["sphere"]]
        if spheres:
            centers = [s.center.to(F64).reshape(3) for s in spheres]
            self.sph_center = torch.stack(centers, 1)[..., None]
            self.sph_radius = col(torch.stack([s.radius.to(F64).reshape(()) for s in spheres]))

    def evaluate(self, frames, distance_only: bool = False, link_frames: bool = True):
        """(distance (B, R), normal (B, R, 3), point_a (B, R, 3) in link_a frames,
        point_b (B, R, 3): link_b frame for moving bodies, else base frame); with
        ``link_frames=False`` both points stay in the base frame; with ``distance_only``
        just the distances (B, R)."""
        caps = self.capsules
        pose = caps.pose(frames, link_frames=link_frames and not distance_only)
        A, D = pose["A"], pose["D"]
        dev = A.device

        def robot(
            group: str,
        ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:  # the robot capsules of a region group: end, axis, radius
            ia = self.idx[group].to(dev)
            return A.index_select(1, ia), D.index_select(1, ia), self.r_a[group].to(A)

        parts = []
        # capsule-capsule kernel arguments per group: robot capsule (end, axis, radius, |axis|^2)
        # and the other capsule, another moving one or a static one (broadcast over B); moved
        # to A's dtype and device at the kernel call
        pairs = {}
        if self.counts["moving"]:
            ib = self.k_b_moving.to(dev)
            other = (A.index_select(1, ib), D.index_select(1, ib), self.r_b_moving, self.len2_b_moving)
            pairs["moving"] = (*robot("moving"), self.len2_a["moving"], *other)
        if self.counts["capsule"]:
            other = (self.cap_a, self.cap_d, self.cap_r, self.cap_len2)
            pairs["capsule"] = (*robot("capsule"), self.len2_a["capsule"], *other)
        if len(pairs) == 2 and not distance_only:
            # with gradients: both groups in one kernel call (measured faster up to ~400
            # configurations; distances alone were not), the inputs concatenated group by group
            # so that every value and gradient is the same element by element
            B = A.shape[-1]
            wide = lambda t: t.to(A).expand(3, t.shape[1], B) if t.dim() == 3 else t.to(A)  # noqa: E731
            moving, static = pairs.values()
            joined = [
                torch.cat([wide(m), wide(c)], 1 if m.dim() == 3 else 0) for m, c in zip(moving, static, strict=True)
            ]
            dist, pa, pb, n = capsule_capsule_regions(*joined)
            if link_frames:  # the other body of a moving pair moves: its own frame
                n_moving = self.counts["moving"]
                pb = torch.cat([caps.to_link(pose, ib, pb[:, :n_moving]), pb[:, n_moving:]], 1)
            parts.append((dist, pa, pb, n))
        else:
            for group, args in pairs.items():
                dist, pa, pb, n = capsule_capsule_regions(*(t.to(A) for t in args))
                if group == "moving" and link_frames and not distance_only:
                    pb = caps.to_link(pose, ib, pb)  # the other body moves: its own frame
                parts.append((dist, pa, pb, n))
        for g, (center, rot, half, signed) in self.boxes.items():
            parts.append(
                capsule_box_regions(
                    *robot(g),
                    center.to(A),
                    rot.to(A),
                    half.to(A),
                    None if signed is None else tuple(t.to(A) if t.is_floating_point() else t.to(dev) for t in signed),
                )
            )
        if self.counts["sphere"]:
            parts.append(
                capsule_sphere_regions(
                    *robot("sphere"),
                    self.len2_a["sphere"].to(A),
                    self.sph_center.to(A),
                    self.sph_radius.to(A),
                )
            )
        if distance_only:
            return (parts[0][0] if len(parts) == 1 else torch.cat([p[0] for p in parts], 0)).T
        if len(parts) == 1:
            dist, pa, pb, n = parts[0]
        else:
            dist = torch.cat([p[0] for p in parts], 0)
            pa, pb, n = (torch.cat([p[i] for p in parts], 1) for i in (1, 2, 3))
        if link_frames:
            pa = caps.to_link(pose, self.k_a, pa)
        return dist.T, n.permute(2, 1, 0), pa.permute(2, 1, 0), pb.permute(2, 1, 0)


def two_arm_distances(arm_a, q_a: torch.Tensor, arm_b, q_b: torch.Tensor, model=None):
    """Capsule distances (T, P) of the model's self-collision pairs between ``arm_a`` and
    ``arm_b`` (two arms of one robot, shared base frame) with BOTH arms moving: ``q_a`` and
    ``q_b`` (T, d) are configurations at the same instants. The providers above hold the
    other arm still; this checks two executed trajectories together. Returns the distances
    and the P pair names ``"link_a|link_b"`` (the pairs the model keeps, see
    :mod:`~geodesic_transfer.collision_fitting.pairs`)."""
    model = model or load_collision_model(robot=arm_a.robot)
    if arm_a.base_link != arm_b.base_link:
        raise CollisionModelError(
            f"two_arm_distances: the arms have different base links ({arm_a.base_link}, {arm_b.base_link})."
        )
    q_a, q_b = arm_a.check_configuration(q_a, "q_a"), arm_b.check_configuration(q_b, "q_b")
    if q_a.shape[0] != q_b.shape[0]:
        raise CollisionModelError(
            f"q_a has {q_a.shape[0]} configurations and q_b {q_b.shape[0]}; give the same instants."
        )
    moving_b = set(arm_b.moving_links())
    pairs = [(p.link_a, p.link_b) for p in model.self_pairs(arm_a.arm) if p.link_b in moving_b]
    links = [list(dict.fromkeys(pair[i] for pair in pairs)) for i in (0, 1)]
    caps = [ArmCapsules(arm, model, names) for arm, names in zip((arm_a, arm_b), links, strict=True)]
    pa, pb = (
        c.pose(arm.joint_frames(q), link_frames=False)
        for c, arm, q in zip(caps, (arm_a, arm_b), (q_a, q_b), strict=True)
    )
    ka = torch.tensor([links[0].index(a) for a, _ in pairs], dtype=torch.long)
    kb = torch.tensor([links[1].index(b) for _, b in pairs], dtype=torch.long)
    col = lambda v: v.reshape(-1, 1).to(pa["A"])  # noqa: E731
    dist, *_ = capsule_capsule_regions(
        pa["A"].index_select(1, ka),
        pa["D"].index_select(1, ka),
        col(caps[0].radius[ka]),
        col(caps[0].len2[ka]),
        pb["A"].index_select(1, kb),
        pb["D"].index_select(1, kb),
        col(caps[1].radius[kb]),
        col(caps[1].len2[kb]),
    )
    return dist.T, tuple(f"{a}|{b}" for a, b in pairs)
