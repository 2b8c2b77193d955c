"""Distance providers of the collision model for the task-space region metric.

:class:`SelfCollisionProvider` (kind ``"self"``): one region per kept self-collision pair of
the arm (``model.self_pairs(arm.arm)``, see :mod:`~geodesic_transfer.collision.self_collision`).
:class:`ObstacleProvider` (kind ``"obstacle"``): one region per (moving arm link, obstacle).
Both return :class:`~geodesic_transfer.metrics.task_space.RegionDistances`:

* ``link_a`` is the moving arm link (the capsule on the robot side) and ``point_a`` the
  primitive's witness point on it, expressed in ``link_a``'s frame;
* when the other body moves with the arm too (a pair inside the arm), ``link_b`` is its
  link and ``point_b`` is in that link's frame; for bodies that are static in the arm's
  base frame (torso, neck, head, platform, clavicles, the other arm held at its
  configuration, obstacles) ``link_b = -1`` and ``point_b`` is in the base frame;
* ``distance`` is the signed primitive distance, ``normal`` the unit vector from the
  robot point towards the other body (``point_b = point_a + distance normal``).

No aggregation: every pair stays its own region. A min over pairs would be non-smooth
where the closest pair switches and a smooth-min would blur the barrier of each pair; with
one region per pair the summed barrier metric keeps the strict guarantee pair by pair, and
the cost is small (all pairs are evaluated in two or three batched primitive calls).

Everything is batched over configurations and differentiable by autograd through the
forward kinematics and the closed-form primitive distances. Static shapes are computed
once per provider; moving capsules are mapped with one batched product from the arm's
``joint_frames`` (only the anchor joint frames of the needed links; the full 25-link
``link_transforms`` is never formed).
"""

from __future__ import annotations

import numpy as np
import torch

from geodesic_transfer.collision.obstacles import as_obstacles, base_from_world
from geodesic_transfer.collision.primitives import (
    Box,
    Capsule,
    Sphere,
    capsule_box,
    capsule_capsule,
    capsule_sphere,
)
from geodesic_transfer.collision.robot_geometry import CapsuleShape, load_collision_model
from geodesic_transfer.errors import CollisionModelError
from geodesic_transfer.metrics.task_space import RegionDistances
from geodesic_transfer.robot.chain import homogeneous

F64 = torch.float64


def other_arm(arm):
    """The robot's other arm (same URDF, base and torso height) from the registry."""
    from geodesic_transfer.robot.registry import ROBOTS, load_robot

    spec = ROBOTS.get(arm.robot)
    sides = [s for s in (spec.arms if spec else ()) if s != arm.arm]
    if len(sides) != 1:
        raise CollisionModelError(
            f"{arm.name}: cannot tell the other arm (robot '{arm.robot}' has arms "
            f"{', '.join(spec.arms) if spec else 'unknown'})."
        )
    kwargs = {}
    if "torso_joint" in arm.frozen_values:
        kwargs["torso_height"] = arm.frozen_values["torso_joint"]
    return load_robot(arm.robot, sides[0], **kwargs)


def other_arm_link_poses(arm, other_arm_q) -> dict[str, torch.Tensor]:
    """``T_base_link`` (4, 4) of the other arm's moving links at ``other_arm_q`` (d,)."""
    other = other_arm(arm)
    q = torch.as_tensor(other_arm_q, dtype=F64)
    if q.dim() != 1:
        raise CollisionModelError(
            f"other_arm_q must be one configuration ({other.dof},), got shape {tuple(q.shape)}"
        )
    q = other.check_configuration(q, "other_arm_q")
    with torch.no_grad():
        T = other.link_transforms(q)[0]
    return {n: T[other.link_index(n)] for n in other.moving_links()}


class ArmCapsules:
    """Capsules of some moving links of an arm, posed from the arm's joint frames.

    Each capsule's end points are stored in its link's *anchor* joint frame (the last arm
    joint moving the link), so ``x = R_anchor(q) p + o_anchor(q)`` is one batched product
    over the needed anchor frames only.
    """

    def __init__(self, arm, model, links):
        self.arm = arm
        self.links = tuple(links)
        q0 = torch.zeros(1, arm.dof, dtype=F64)
        frames = arm.joint_frames(q0)
        T0 = arm.link_transforms(q0, frames)[0]
        anchors, ends, T_al, radii = [], [], [], []
        for link in self.links:
            i = arm.link_index(link)
            anchor = arm.link_anchor[i]
            if anchor < 0:
                raise CollisionModelError(f"link '{link}' does not move with {arm.name}.")
            body = model.body(link)
            if not isinstance(body, CapsuleShape):
                raise CollisionModelError(
                    f"link '{link}' moves with {arm.name} but its body is a {body.kind}; "
                    f"moving links must be capsules (bodies.{link}.type)."
                )
            T_anchor = homogeneous(frames.rotation[0, anchor], frames.origin[0, anchor])
            T = torch.linalg.solve(T_anchor, T0[i])  # link pose in the anchor frame
            pts = torch.as_tensor(np.stack([body.a, body.b]), dtype=F64)
            ends.append(pts @ T[:3, :3].T + T[:3, 3])
            T_al.append(T)
            anchors.append(anchor)
            radii.append(body.radius)
        self.anchor = torch.tensor(anchors, dtype=torch.long)
        self.ends = torch.stack(ends)  # (K, 2, 3) in the anchor frames
        T_al = torch.stack(T_al)
        self.R_al, self.p_al = T_al[:, :3, :3], T_al[:, :3, 3]  # link in anchor frame
        self.radius = torch.tensor(radii, dtype=F64)  # (K,)
        self.len2 = (self.ends[:, 1] - self.ends[:, 0]).pow(2).sum(-1)  # (K,) constant

    def pose(self, frames) -> dict[str, torch.Tensor]:
        """Region-major capsule geometry: end point ``A`` and axis ``D`` (3, K, B) in the base
        frame, link rotations ``R`` (3, 3, K, B) and origins ``o`` (3, K, B)."""
        R = frames.rotation[:, self.anchor]  # (B, K, 3, 3)
        o = frames.origin[:, self.anchor]  # (B, K, 3)
        X = torch.einsum("bkij,knj->bkni", R, self.ends.to(R)) + o[:, :, None, :]
        R_link = R @ self.R_al.to(R)
        o_link = torch.einsum("bkij,kj->bki", R, self.p_al.to(R)) + o
        return {
            "A": X[:, :, 0].permute(2, 1, 0).contiguous(),
            "D": (X[:, :, 1] - X[:, :, 0]).permute(2, 1, 0).contiguous(),
            "R": R_link.permute(2, 3, 1, 0).contiguous(),
            "o": o_link.permute(2, 1, 0).contiguous(),
        }

    @staticmethod
    def to_link(pose, k: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """Base-frame points x (3, R, B) on the links of capsules k (R,) -> link frames."""
        R = pose["R"].index_select(2, k)  # (3, 3, R, B)
        w = x - pose["o"].index_select(1, k)
        return (R * w[:, None]).sum(0)  # R^T w


# --------------------------------------------------------------------------- lean kernels
#
# The pair kernels below evaluate the same closed forms as
# geodesic_transfer.collision.primitives (Ericson's segment-segment parameters, the exact
# convex piecewise-quadratic segment-box minimisation, the capsule-sphere projection) in a
# region-major, component-first layout: vectors are (3, R, B) tensors and scalars (R, B)
# (R regions, B configurations; region constants are (R, 1) / (3, R, 1)), so every vector
# operation is one torch call on contiguous memory, a dot product is (u * v).sum(0), and
# gathering the regions' capsules copies whole rows. The rare degenerate cases
# (intersecting axes, a capsule axis inside a box, a sphere centre on an axis) are handed
# to the public primitives on just those elements. Tests check these kernels against the
# primitives (which are checked against coal).

_TINY_SQ = 1e-24
_PARALLEL_SIN2 = 1e-14


def _dot(u: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    return (u * v).sum(0)


def _rows(t: torch.Tensor) -> torch.Tensor:
    """(3, R, B) -> (R, B, 3)."""
    return t.permute(1, 2, 0)


def _patch(base: torch.Tensor, mask: torch.Tensor, values: torch.Tensor) -> torch.Tensor:
    """Replace the (R, B) entries of ``mask`` in ``base`` ((R, B) or (3, R, B)) by ``values``."""
    idx = torch.nonzero(mask, as_tuple=True)
    if base.dim() == 2:
        return base.index_put(idx, values)
    return _rows(base).index_put(idx, values).permute(2, 0, 1)


def _capsule_capsule_lean(a1, d1, r1, aa, a2, d2, r2, ee):
    """Capsules (a1, d1 = b1 - a1, r1) vs (a2, d2, r2), with aa = |d1|^2 > 0 and
    ee = |d2|^2 > 0 given (rigid segments have constant lengths)."""
    r = a1 - a2
    b, c, f = _dot(d1, d2), _dot(d1, r), _dot(d2, r)
    denom = aa * ee - b * b
    nonpar = denom > _PARALLEL_SIN2 * aa * ee
    s = torch.where(nonpar, ((b * f - c * ee) / torch.where(nonpar, denom, 1.0)).clamp(0, 1), 0.0)
    t = (b * s + f) / ee
    s = torch.where(t < 0, (-c / aa).clamp(0, 1), torch.where(t > 1, ((b - c) / aa).clamp(0, 1), s))
    t = t.clamp(0, 1)
    p = torch.addcmul(a1, s, d1)
    q = torch.addcmul(a2, t, d2)
    v = q - p
    sq = _dot(v, v)
    ok = sq > _TINY_SQ
    n = v / torch.sqrt(torch.where(ok, sq, 1.0))
    if not bool(ok.all()):  # intersecting axes: the primitive's fallback normal
        bad = ~ok
        ref = capsule_capsule(
            Capsule(_rows(a1.expand_as(v))[bad], _rows((a1 + d1).expand_as(v))[bad],
                    r1.expand_as(sq)[bad]),
            Capsule(_rows(a2.expand_as(v))[bad], _rows((a2 + d2).expand_as(v))[bad],
                    r2.expand_as(sq)[bad]),
        )
        n = _patch(n, bad, ref.normal)
    gap = _dot(v, n)
    return gap - r1 - r2, torch.addcmul(p, r1, n), torch.addcmul(q, -r2, n), n


def _capsule_sphere_lean(a, d, r, aa, m, rs):
    t = (_dot(m - a, d) / aa).clamp(0, 1)
    p = torch.addcmul(a, t, d)
    v = m - p
    sq = _dot(v, v)
    ok = sq > _TINY_SQ
    n = v / torch.sqrt(torch.where(ok, sq, 1.0))
    if not bool(ok.all()):
        bad = ~ok
        ref = capsule_sphere(
            Capsule(_rows(a)[bad], _rows(a + d)[bad], r.expand_as(sq)[bad]),
            Sphere(_rows(m.expand_as(v))[bad], rs.expand_as(sq)[bad]),
        )
        n = _patch(n, bad, ref.normal)
    gap = _dot(v, n)
    return gap - r - rs, torch.addcmul(p, r, n), torch.addcmul(m, -rs, n), n


def _capsule_box_lean(a, d, r, center, rot, half):
    """Capsule (a, d = b - a, r) vs static boxes: center (3, R, 1), rot (R, 3, 3) (box ->
    base), half (3, R, 1). Segment outside the box: the exact minimiser of the convex,
    piecewise quadratic f(t) = |p(t) - clamp(p(t))|^2, i.e. the root of its piecewise linear,
    non-decreasing derivative, bracketed by the break points t = (+-h_i - a_i) / d_i; axis
    meeting the box: the primitive (exact penetration depth)."""
    rt = rot.permute(2, 1, 0)[..., None]  # (3 i, 3 j, R, 1): R_ji
    al = (rt * (a - center)[None]).sum(1)  # box frame: R^T (a - c)
    dl = (rt * d[None]).sum(1)
    valid = dl.abs() > 1e-15
    ds = torch.where(valid, dl, 1.0)
    t_hi = torch.where(valid, ((half - al) / ds).clamp(0, 1), 0.0)
    t_lo = torch.where(valid, ((-half - al) / ds).clamp(0, 1), 0.0)
    zero = torch.zeros_like(t_hi[:1])
    T = torch.cat([zero, zero + 1.0, t_hi, t_lo], dim=0)  # (8, R, B) candidates
    u = al[:, None] + T[None] * dl[:, None]  # (3, 8, R, B)
    h4 = half[:, None]
    e = u - torch.minimum(torch.maximum(u, -h4), h4)
    fp = (dl[:, None] * e).sum(0)  # f'(t) / 2 at the candidates
    neg = fp < 0
    t_l, k_l = torch.where(neg, T, -2.0).max(0)  # last candidate with f' < 0
    t_h, k_h = torch.where(neg, 2.0, T).min(0)  # first with f' >= 0
    fp_l = fp.gather(0, k_l[None])[0]
    fp_h = fp.gather(0, k_h[None])[0]
    slope = fp_h - fp_l
    has_l = t_l >= 0  # else f'(0) >= 0: t = 0
    has_h = t_h <= 1  # else f'(1) < 0: t = 1
    interp = t_l - fp_l * (t_h - t_l) / torch.where(slope > 0, slope, 1.0)
    t_star = torch.where(has_l, torch.where(has_h, interp, t_l), T[0])
    s = torch.addcmul(al, t_star, dl)
    x = torch.minimum(torch.maximum(s, -half), half)
    w = x - s
    sq = _dot(w, w)
    outside = sq > _TINY_SQ
    n_l = w / torch.sqrt(torch.where(outside, sq, 1.0))
    gap = _dot(w, n_l)
    rb = rot.permute(1, 2, 0)[..., None]  # (3 i, 3 j, R, 1): R_ij
    n = (rb * n_l[None]).sum(1)
    pa = (rb * torch.addcmul(s, r, n_l)[None]).sum(1) + center
    pb = (rb * x[None]).sum(1) + center
    dist = gap - r
    if not bool(outside.all()):  # the capsule axis meets the box: penetration depth
        bad = ~outside
        Bn = sq.shape[1]
        ref = capsule_box(
            Capsule(_rows(a)[bad], _rows(a + d)[bad], r.expand_as(sq)[bad]),
            Box(_rows(center.expand(3, -1, Bn))[bad], rot[:, None].expand(-1, Bn, 3, 3)[bad],
                _rows(half.expand(3, -1, Bn))[bad]),
        )
        dist = _patch(dist, bad, ref.distance)
        n = _patch(n, bad, ref.normal)
        pa = _patch(pa, bad, ref.point_a)
        pb = _patch(pb, bad, ref.point_b)
    return dist, pa, pb, n


class _PairEvaluator:
    """Evaluates regions (robot capsule k_a, other body), grouped by primitive type.

    Other bodies: ``("moving", k)`` another capsule of the same ArmCapsules, or a static
    base-frame primitive ``("capsule"|"box"|"sphere", primitive)``. Outputs come in the
    group order ``order`` (indices into ``regions``): moving capsules, static capsules,
    boxes, spheres.
    """

    GROUPS = ("moving", "capsule", "box", "sphere")

    def __init__(self, capsules: ArmCapsules, regions):
        self.capsules = capsules
        groups = {g: [] for g in self.GROUPS}
        for r, (ka, (kind, other)) in enumerate(regions):
            if kind not in groups:  # pragma: no cover - internal
                raise CollisionModelError(f"unknown body kind {kind}")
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
        if bool((len2 <= 1e-20).any()):
            raise CollisionModelError("a robot capsule of the collision model has zero length.")
        boxes = [other for _, _, other in groups["box"]]
        if boxes:
            self.box_center = torch.stack([b.center.to(F64).reshape(3) for b in boxes], 1)[..., None]
            self.box_rot = torch.stack([b.rotation.to(F64).reshape(3, 3) for b in boxes])
            self.box_half = torch.stack(
                [b.half_size.to(F64).expand(3) for b in boxes], 1)[..., None]
        spheres = [other for _, _, other in groups["sphere"]]
        if spheres:
            self.sph_center = torch.stack([s.center.to(F64).reshape(3) for s in spheres], 1)[..., None]
            self.sph_radius = col(torch.stack([s.radius.to(F64).reshape(()) for s in spheres]))

    def evaluate(self, frames):
        """(distance (B, R), normal (B, R, 3), point_a (B, R, 3) in link_a frames,
        point_b (B, R, 3): link_b frame for moving bodies, else base frame)."""
        caps = self.capsules
        pose = caps.pose(frames)
        A, D = pose["A"], pose["D"]
        X = A
        parts = []
        if self.counts["moving"]:
            ia, ib = self.idx["moving"], self.k_b_moving
            dist, pa, pb, n = _capsule_capsule_lean(
                A.index_select(1, ia), D.index_select(1, ia), self.r_a["moving"].to(X),
                self.len2_a["moving"].to(X), A.index_select(1, ib), D.index_select(1, ib),
                self.r_b_moving.to(X), self.len2_b_moving.to(X),
            )
            pb = caps.to_link(pose, ib, pb)  # the other body moves: its own frame
            parts.append((dist, pa, pb, n))
        if self.counts["capsule"]:
            ia = self.idx["capsule"]
            parts.append(_capsule_capsule_lean(
                A.index_select(1, ia), D.index_select(1, ia), self.r_a["capsule"].to(X),
                self.len2_a["capsule"].to(X), self.cap_a.to(X), self.cap_d.to(X),
                self.cap_r.to(X), self.cap_len2.to(X),
            ))
        if self.counts["box"]:
            ia = self.idx["box"]
            parts.append(_capsule_box_lean(
                A.index_select(1, ia), D.index_select(1, ia), self.r_a["box"].to(X),
                self.box_center.to(X), self.box_rot.to(X), self.box_half.to(X),
            ))
        if self.counts["sphere"]:
            ia = self.idx["sphere"]
            parts.append(_capsule_sphere_lean(
                A.index_select(1, ia), D.index_select(1, ia), self.r_a["sphere"].to(X),
                self.len2_a["sphere"].to(X), self.sph_center.to(X), self.sph_radius.to(X),
            ))
        if len(parts) == 1:
            dist, pa, pb, n = parts[0]
        else:
            dist = torch.cat([p[0] for p in parts], 0)
            pa, pb, n = (torch.cat([p[i] for p in parts], 1) for i in (1, 2, 3))
        pa = caps.to_link(pose, self.k_a, pa)
        return dist.T, n.permute(2, 1, 0), pa.permute(2, 1, 0), pb.permute(2, 1, 0)


def _static_primitive(shape, T: torch.Tensor):
    prim = shape.in_frame(T.to(F64))
    return ("capsule" if shape.kind == "capsule" else "box"), prim


class SelfCollisionProvider:
    """Self-collision distances of one arm: one region per kept pair of ``model``.

    Args:
        arm: RobotArm (e.g. ``load_robot("armar6", "right")``).
        model: CollisionModel (default: :func:`load_collision_model`).
        other_arm_q: (d,) configuration of the other arm, held fixed (default: the arm's
            frozen values of those joints, as in ``arm.link_transforms``).
    """

    kind = "self"

    def __init__(self, arm, model=None, other_arm_q=None):
        model = model or load_collision_model()
        self.arm = arm
        self.model = model
        self.pairs = model.self_pairs(arm.arm)
        if model.robot != arm.robot:
            raise CollisionModelError(
                f"collision model is for robot '{model.robot}', the arm is {arm.name}"
            )
        moving = set(arm.moving_links())
        moving_links = []
        for p in self.pairs:
            if p.link_a not in moving:
                raise CollisionModelError(
                    f"self-collision pair ({p.link_a}, {p.link_b}): link_a must move with "
                    f"{arm.name}; moving links are {', '.join(sorted(moving))}"
                )
            for n in (p.link_a, p.link_b):
                if n in moving and n not in moving_links:
                    moving_links.append(n)
        self.capsules = ArmCapsules(arm, model, moving_links)
        k = {n: i for i, n in enumerate(moving_links)}
        q0 = torch.zeros(1, arm.dof, dtype=F64)
        with torch.no_grad():
            T0 = arm.link_transforms(q0)[0]
        static_pose = {n: T0[arm.link_index(n)] for n in arm.link_names}
        if other_arm_q is not None:
            static_pose.update(other_arm_link_poses(arm, other_arm_q))
        regions = []
        for p in self.pairs:
            if p.link_b in moving:
                regions.append((k[p.link_a], ("moving", k[p.link_b])))
            else:
                regions.append((k[p.link_a],
                                _static_primitive(model.body(p.link_b), static_pose[p.link_b])))
        self._eval = _PairEvaluator(self.capsules, regions)
        self.num_regions = len(self.pairs)
        self.link_a = torch.tensor([arm.link_index(p.link_a) for p in self.pairs], dtype=torch.long)
        self.link_b = torch.tensor(
            [arm.link_index(p.link_b) if p.link_b in moving else -1 for p in self.pairs],
            dtype=torch.long,
        )
        self.region_names = tuple(f"{p.link_a}|{p.link_b}" for p in self.pairs)

    def distances(self, q: torch.Tensor, frames=None) -> RegionDistances:
        q2 = self.arm.check_configuration(q)
        frames = frames or self.arm.joint_frames(q2)
        d, n, pa, pb = self._eval.evaluate(frames)
        return RegionDistances(d, n, self.link_a, pa, self.link_b, pb)


class ObstacleProvider:
    """Obstacle distances of one arm: one region per (moving arm link, obstacle).

    Args:
        arm: RobotArm.
        model: CollisionModel (default: :func:`load_collision_model`).
        obstacles: obstacle objects (:mod:`~geodesic_transfer.collision.obstacles`) or
            config mappings, in the world frame (URDF root link).
        links: the arm links checked (default: every moving link with a collision body).

    Regions are ordered obstacle-major: region ``o * len(links) + l``.
    """

    kind = "obstacle"

    def __init__(self, arm, model=None, obstacles=(), links=None):
        model = model or load_collision_model()
        self.arm = arm
        self.model = model
        self.obstacles = as_obstacles(obstacles)
        if links is None:
            links = [n for n in arm.moving_links() if n in model.bodies]
        self.links = tuple(links)
        self.capsules = ArmCapsules(arm, model, self.links)
        T_bw = base_from_world(arm)
        regions = []
        for ob in self.obstacles:
            prim = ob.primitive(T_bw)
            for k in range(len(self.links)):
                regions.append((k, (ob.kind, prim)))
        self.num_regions = len(regions)
        self._eval = _PairEvaluator(self.capsules, regions) if regions else None
        idx = [arm.link_index(n) for n in self.links]
        self.link_a = torch.tensor(idx * len(self.obstacles), dtype=torch.long)
        self.link_b = torch.full((self.num_regions,), -1, dtype=torch.long)
        self.region_names = tuple(
            f"{n}|{ob.name or f'obstacle[{o}]'}"
            for o, ob in enumerate(self.obstacles) for n in self.links
        )

    def distances(self, q: torch.Tensor, frames=None) -> RegionDistances:
        q2 = self.arm.check_configuration(q)
        if self._eval is None:
            B = q2.shape[0]
            z = q2.new_zeros(B, 0, 3)
            return RegionDistances(q2.new_zeros(B, 0), z, self.link_a, z, self.link_b, z)
        frames = frames or self.arm.joint_frames(q2)
        d, n, pa, pb = self._eval.evaluate(frames)
        return RegionDistances(d, n, self.link_a, pa, self.link_b, pb)
