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
    joint moving the link), so ``x = R_anchor(q) p + o_anchor(q)`` is one batched product.
    """

    def __init__(self, arm, model, links):
        self.arm = arm
        self.links = tuple(links)
        q0 = torch.zeros(1, arm.dof, dtype=F64)
        frames = arm.joint_frames(q0)
        T0 = arm.link_transforms(q0, frames)[0]
        anchors, ends, T_link_anchor, radii = [], [], [], []
        for link in self.links:
            i = arm.link_index(link)
            anchor = arm.link_anchor[i]
            if anchor < 0:
                raise CollisionModelError(f"link '{link}' does not move with {arm.name}.")
            body = model.body(link)
            if not isinstance(body, CapsuleShape):
                raise CollisionModelError(
                    f"link '{link}' moves with {arm.name} but its body is a {body.kind}; "
                    "moving links must be capsules (bodies.{link}.type)."
                )
            T_anchor = homogeneous(frames.rotation[0, anchor], frames.origin[0, anchor])
            T_al = torch.linalg.solve(T_anchor, T0[i])  # link pose in the anchor frame
            pts = torch.as_tensor(np.stack([body.a, body.b]), dtype=F64)
            ends.append(pts @ T_al[:3, :3].T + T_al[:3, 3])
            T_link_anchor.append(torch.linalg.inv(T_al))
            anchors.append(anchor)
            radii.append(body.radius)
        self.anchor = torch.tensor(anchors, dtype=torch.long)
        self.ends = torch.stack(ends)  # (K, 2, 3) in anchor frames
        self.T_link_anchor = torch.stack(T_link_anchor)  # (K, 4, 4)
        self.radius = torch.tensor(radii, dtype=F64)  # (K,)
        self.link_index = torch.tensor([arm.link_index(n) for n in self.links], dtype=torch.long)

    def endpoints(self, frames) -> torch.Tensor:
        """(B, K, 2, 3) capsule end points in the base frame."""
        R = frames.rotation[:, self.anchor]  # (B, K, 3, 3)
        o = frames.origin[:, self.anchor]  # (B, K, 3)
        ends = self.ends.to(R)
        return torch.einsum("bkij,knj->bkni", R, ends) + o[:, :, None, :]

    def to_link(self, frames, k: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """Base-frame points x (3, B, R) on capsules k (R,) -> their links' frames (3, B, R)."""
        anchor = self.anchor[k]
        R = frames.rotation[:, anchor].permute(2, 3, 0, 1)  # (3 i, 3 j, B, R): R_ij
        o = frames.origin[:, anchor].permute(2, 0, 1)  # (3, B, R)
        y = (R * (x - o)[:, None]).sum(0)  # R^T (x - o)
        T = self.T_link_anchor[k].to(x)
        Rl = T[:, :3, :3].permute(1, 2, 0)[:, :, None, :]  # (3, 3, 1, R)
        return (Rl * y[None]).sum(1) + T[:, :3, 3].T[:, None, :]


# --------------------------------------------------------------------------- lean kernels
#
# The pair kernels below evaluate the same closed forms as
# geodesic_transfer.collision.primitives (Ericson's segment-segment parameters, the exact
# convex piecewise-quadratic segment-box minimisation, the capsule-sphere projection) in a
# component-first layout: vectors are (3, B, R) tensors, so every vector operation is one
# torch call on contiguous memory and a dot product is (u * v).sum(0). The rare degenerate
# cases (intersecting axes, a capsule axis inside a box, a sphere centre on an axis) are
# delegated to the public primitives on just those elements. Tests check these kernels
# against the primitives (which are checked against coal).

_TINY_SQ = 1e-24
_PARALLEL_SIN2 = 1e-14


def _dot(u: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    return (u * v).sum(0)


def _rows(t: torch.Tensor) -> torch.Tensor:
    """(3, B, R) -> (B, R, 3)."""
    return t.permute(1, 2, 0)


def _patch(base: torch.Tensor, mask: torch.Tensor, values: torch.Tensor) -> torch.Tensor:
    """Replace the (B, R) entries of ``mask`` in ``base`` ((B, R) or (3, B, R)) by ``values``."""
    idx = torch.nonzero(mask, as_tuple=True)
    if base.dim() == 2:
        return base.index_put(idx, values)
    return _rows(base).index_put(idx, values).permute(2, 0, 1)


def _capsule_capsule_lean(a1, d1, r1, aa, a2, d2, r2, ee):
    """Capsules (a1, d1 = b1 - a1, r1) vs (a2, d2, r2): (3, B, R) vectors, (R,) constants
    with aa = |d1|^2 > 0 and ee = |d2|^2 > 0 (rigid segments have constant lengths)."""
    r = a1 - a2
    b, c, f = _dot(d1, d2), _dot(d1, r), _dot(d2, r)
    denom = aa * ee - b * b
    nonpar = denom > _PARALLEL_SIN2 * aa * ee
    s = torch.where(nonpar, ((b * f - c * ee) / torch.where(nonpar, denom, 1.0)).clamp(0, 1), 0.0)
    t = (b * s + f) / ee
    s = torch.where(t < 0, (-c / aa).clamp(0, 1), torch.where(t > 1, ((b - c) / aa).clamp(0, 1), s))
    t = t.clamp(0, 1)
    p = a1 + s * d1
    q = a2 + t * d2
    v = q - p
    sq = _dot(v, v)
    ok = sq > _TINY_SQ
    n = v / torch.sqrt(torch.where(ok, sq, 1.0))
    if not bool(ok.all()):  # intersecting axes: the primitive's fallback normal
        bad = ~ok
        ref = capsule_capsule(
            Capsule(_rows(a1)[bad], _rows(a1 + d1)[bad], r1.expand_as(sq)[bad]),
            Capsule(_rows(a2)[bad], _rows(a2 + d2)[bad], r2.expand_as(sq)[bad]),
        )
        n = _patch(n, bad, ref.normal)
    gap = _dot(v, n)
    return gap - r1 - r2, p + r1 * n, q - r2 * n, n


def _capsule_sphere_lean(a, d, r, aa, m, rs):
    t = (_dot(m - a, d) / aa).clamp(0, 1)
    p = a + t * d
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
    return gap - r - rs, p + r * n, m - rs * n, n


def _capsule_box_lean(a, d, r, center, rot, half):
    """Capsule (a, d = b - a, r) vs static boxes: center (3, 1, R), rot (R, 3, 3) (box ->
    base), half (3, 1, R). Segment outside the box: exact minimiser of the convex, piecewise
    quadratic f(t) = |p(t) - clamp(p(t))|^2 (the root of its piecewise linear derivative,
    bracketed by the break points); axis intersecting the box: the primitive."""
    rt = rot.permute(2, 1, 0)[:, :, None, :]  # (3 i, 3 j, 1, R): R_ji
    al = (rt * (a - center)[None]).sum(1)  # box frame: R^T (a - c)
    dl = (rt * d[None]).sum(1)
    valid = dl.abs() > 1e-15
    ds = torch.where(valid, dl, 1.0)
    t_hi = torch.where(valid, ((half - al) / ds).clamp(0, 1), 0.0)
    t_lo = torch.where(valid, ((-half - al) / ds).clamp(0, 1), 0.0)
    zero = torch.zeros_like(t_hi[:1])
    T = torch.cat([zero, zero + 1.0, t_hi, t_lo], dim=0)  # (8, B, R) candidates
    u = al[:, None] + T[None] * dl[:, None]  # (3, 8, B, R)
    h4 = half[:, None]
    e = u - torch.minimum(torch.maximum(u, -h4), h4)
    fp = (dl[:, None] * e).sum(0)  # f'(t)/2 at the candidates, non-decreasing in t
    neg = fp < 0
    big = torch.full_like(T, 2.0)
    t_l, k_l = torch.where(neg, T, -big).max(0)
    t_h, k_h = torch.where(neg, big, T).min(0)
    fp_l = fp.gather(0, k_l[None])[0]
    fp_h = fp.gather(0, k_h[None])[0]
    slope = fp_h - fp_l
    has_l = t_l >= 0
    has_h = t_h <= 1
    interp = t_l - fp_l * (t_h - t_l) / torch.where(slope > 0, slope, 1.0)
    t_star = torch.where(has_l & has_h, interp, torch.where(has_l, t_l, t_h))
    t_star = torch.where(has_l, t_star, T[0])  # f'(0) >= 0: t = 0
    s = al + t_star * dl
    x = torch.minimum(torch.maximum(s, -half), half)
    w = x - s
    sq = _dot(w, w)
    outside = sq > _TINY_SQ
    n_l = w / torch.sqrt(torch.where(outside, sq, 1.0))
    gap = _dot(w, n_l)
    rot_b = rot.permute(1, 2, 0)[:, :, None, :]  # (3 i, 3 j, 1, R): R_ij
    to_base = lambda v: (rot_b * v[None]).sum(1)  # noqa: E731
    n = to_base(n_l)
    pa = to_base(s + r * n_l) + center
    pb = to_base(x) + center
    dist = gap - r
    if not bool(outside.all()):  # the capsule axis meets the box: penetration depth
        bad = ~outside
        B = sq.shape[0]
        ref = capsule_box(
            Capsule(_rows(a)[bad], _rows(a + d)[bad], r.expand_as(sq)[bad]),
            Box(_rows(center.expand(3, B, -1))[bad], rot.expand(B, -1, -1, -1)[bad],
                _rows(half.expand(3, B, -1))[bad]),
        )
        dist = _patch(dist, bad, ref.distance)
        n = _patch(n, bad, ref.normal)
        pa = _patch(pa, bad, ref.point_a)
        pb = _patch(pb, bad, ref.point_b)
    return dist, pa, pb, n


class _PairEvaluator:
    """Evaluates regions (robot capsule k_a, other body) grouped by primitive type.

    Other bodies: ``("moving", k)`` another capsule of the same ArmCapsules, or a static
    base-frame primitive ``("capsule"|"box"|"sphere", primitive)``.
    """

    def __init__(self, capsules: ArmCapsules, regions):
        self.capsules = capsules
        self.R = len(regions)
        K = len(capsules.links)
        groups = {"cc": [], "box": [], "sphere": []}
        cc_b, static_caps, boxes, spheres = [], [], [], []
        for r, (ka, (kind, other)) in enumerate(regions):
            if kind == "moving":
                groups["cc"].append((r, ka))
                cc_b.append(other)
            elif kind == "capsule":
                groups["cc"].append((r, ka))
                cc_b.append(K + len(static_caps))
                static_caps.append(other)
            elif kind == "box":
                groups["box"].append((r, ka))
                boxes.append(other)
            elif kind == "sphere":
                groups["sphere"].append((r, ka))
                spheres.append(other)
            else:  # pragma: no cover - internal
                raise CollisionModelError(f"unknown body kind {kind}")
        lt = lambda v: torch.tensor(v, dtype=torch.long)  # noqa: E731
        self.cc_a = lt([ka for _, ka in groups["cc"]])
        self.box_a = lt([ka for _, ka in groups["box"]])
        self.sph_a = lt([ka for _, ka in groups["sphere"]])
        self.cc_b = lt(cc_b)
        # static capsules: end point a and axis d = b - a, (3, 1, S)
        if static_caps:
            sa = torch.stack([c.a.to(F64).reshape(3) for c in static_caps], 1)
            sb = torch.stack([c.b.to(F64).reshape(3) for c in static_caps], 1)
            srad = torch.stack([c.radius.to(F64).reshape(()) for c in static_caps])
        else:
            sa = sb = torch.zeros(3, 0, dtype=F64)
            srad = torch.zeros(0, dtype=F64)
        self.static_a, self.static_d = sa[:, None], (sb - sa)[:, None]
        rob_len2 = (capsules.ends[:, 1] - capsules.ends[:, 0]).pow(2).sum(-1)  # (K,)
        self.all_radius = torch.cat([capsules.radius, srad])
        self.all_len2 = torch.cat([rob_len2, (sb - sa).pow(2).sum(0)])
        if bool((self.all_len2 <= 1e-20).any()):
            raise CollisionModelError(
                "a capsule of the collision model or an obstacle capsule has zero length; "
                "model it as a sphere (SphereObstacle) or give it a length > 1e-10 m."
            )
        if boxes:
            self.box_center = torch.stack([b.center.to(F64) for b in boxes], 1)[:, None]
            self.box_rot = torch.stack([b.rotation.to(F64) for b in boxes])
            self.box_half = torch.stack([b.half_size.to(F64).expand(3) for b in boxes], 1)[:, None]
        if spheres:
            self.sph_center = torch.stack([s.center.to(F64) for s in spheres], 1)[:, None]
            self.sph_radius = torch.stack([s.radius.to(F64).reshape(()) for s in spheres])
        order = [r for g in ("cc", "box", "sphere") for r, _ in groups[g]]
        self.inverse = torch.empty(self.R, dtype=torch.long)
        self.inverse[lt(order)] = torch.arange(self.R)
        self.k_a = lt([ka for ka, _ in regions])
        self.k_b = lt([other if kind == "moving" else 0 for _, (kind, other) in regions])
        self.b_moves = torch.tensor([kind == "moving" for _, (kind, _) in regions])
        self.any_b_moves = bool(self.b_moves.any())

    def evaluate(self, frames):
        caps = self.capsules
        X = caps.endpoints(frames)  # (B, K, 2, 3)
        A = X[:, :, 0].permute(2, 0, 1)  # (3, B, K)
        D = (X[:, :, 1] - X[:, :, 0]).permute(2, 0, 1)
        B = X.shape[0]
        r_rob, len2 = caps.radius.to(X), self.all_len2.to(X)
        parts = []
        if len(self.cc_a):
            A_all = torch.cat([A, self.static_a.to(X).expand(3, B, -1)], dim=2)
            D_all = torch.cat([D, self.static_d.to(X).expand(3, B, -1)], dim=2)
            ia, ib = self.cc_a, self.cc_b
            parts.append(_capsule_capsule_lean(
                A[:, :, ia], D[:, :, ia], r_rob[ia], len2[ia],
                A_all[:, :, ib], D_all[:, :, ib], self.all_radius.to(X)[ib], len2[ib],
            ))
        if len(self.box_a):
            ia = self.box_a
            parts.append(_capsule_box_lean(A[:, :, ia], D[:, :, ia], r_rob[ia],
                                           self.box_center.to(X), self.box_rot.to(X),
                                           self.box_half.to(X)))
        if len(self.sph_a):
            ia = self.sph_a
            parts.append(_capsule_sphere_lean(A[:, :, ia], D[:, :, ia], r_rob[ia], len2[ia],
                                              self.sph_center.to(X), self.sph_radius.to(X)))
        inv = self.inverse
        distance = torch.cat([p[0] for p in parts], dim=1)[:, inv]
        point_a = torch.cat([p[1] for p in parts], dim=2)[:, :, inv]
        point_b = torch.cat([p[2] for p in parts], dim=2)[:, :, inv]
        normal = torch.cat([p[3] for p in parts], dim=2)[:, :, inv]
        local_a = caps.to_link(frames, self.k_a, point_a)
        if self.any_b_moves:
            local_b = caps.to_link(frames, self.k_b, point_b)
            point_b = torch.where(self.b_moves[None, None], local_b, point_b)
        return distance, _rows(normal), _rows(local_a), _rows(point_b)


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
