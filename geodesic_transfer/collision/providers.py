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

A compound body (ARMAR-6's platform: two boxes) gives one region per part. The other arm
is held at ``other_arm_q`` (default: the arm's frozen values of those joints, i.e. what
``arm.link_transforms`` shows, 0 unless ``frozen_joints`` says otherwise).

No aggregation: every pair stays its own region. A min over pairs would be non-smooth
where the closest pair switches and a smooth-min would blur the barrier of each pair; with
one region per pair the summed barrier metric keeps the strict guarantee pair by pair, and
the cost is small (all pairs are evaluated in two or three batched primitive calls).

Everything is batched over configurations and differentiable by autograd through the
forward kinematics and the closed-form primitive distances. Static shapes are computed
once per provider; moving capsules are mapped with one batched product from the arm's
``joint_frames`` (only the anchor joint frames of the needed links; the full 25-link
``link_transforms`` is never formed), and the pair distances run in lean, region-major
kernels with the primitives' closed forms (see below). Timing: see
:mod:`geodesic_transfer.benchmarks.collision`.
"""

from __future__ import annotations

import numpy as np
import torch

from geodesic_transfer.collision.obstacles import as_obstacles, base_from_world
from geodesic_transfer.collision.primitives import (
    Capsule,
    Sphere,
    capsule_capsule,
    capsule_sphere,
)
from geodesic_transfer.collision.robot_geometry import (
    CapsuleShape,
    body_parts,
    load_collision_model,
)
from geodesic_transfer.errors import CollisionModelError
from geodesic_transfer.metrics.task_space import RegionDistances
from geodesic_transfer.robot.chain import homogeneous
from geodesic_transfer.robot.kinematics_cache import forget_at_block_exit, in_shared_kinematics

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


def first_beyond_limits(arm, q) -> int | None:
    """The first joint of one configuration q (d,) of ``arm`` outside [lower, upper]; None if
    every joint is within its limits (at a limit is within)."""
    q = torch.as_tensor(q, dtype=F64).reshape(-1)
    beyond = torch.nonzero((q < arm.lower) | (q > arm.upper)).flatten().tolist()
    return beyond[0] if beyond else None


def other_arm_link_poses(arm, other_arm_q) -> dict[str, torch.Tensor]:
    """``T_base_link`` (4, 4) of the other arm's moving links at ``other_arm_q`` (d,)."""
    other = other_arm(arm)
    q = torch.as_tensor(other_arm_q, dtype=F64)
    if q.dim() != 1:
        raise CollisionModelError(f"other_arm_q must be one configuration ({other.dof},), got shape {tuple(q.shape)}")
    q = other.check_configuration(q, "other_arm_q")
    j = first_beyond_limits(other, q)
    if j is not None:
        values = q.reshape(-1)
        raise CollisionModelError(
            f"other_arm_q[{j}] = {float(values[j])!r} is outside the limits [{float(other.lower[j])!r}, "
            f"{float(other.upper[j])!r}] of {other.joint_names[j]}; give a configuration within them."
        )
    with torch.no_grad():
        T = other.link_transforms(q)[0]
    return {n: T[other.link_index(n)] for n in other.moving_links()}


def link_transforms_with_other_arm(arm, q: torch.Tensor, other_arm_q=None) -> torch.Tensor:
    """``T_base_link`` (B, L, 4, 4) of all links of ``arm`` at q (B, d), with the other arm's
    moving links at ``other_arm_q`` (d,) instead of the arm's frozen values, as the
    collision providers place them (None: the frozen values)."""
    with torch.no_grad():
        T = arm.link_transforms(q).clone()
        if other_arm_q is not None:
            for name, T_other in other_arm_link_poses(arm, other_arm_q).items():
                if name in arm.link_names:
                    T[:, arm.link_index(name)] = T_other.to(T)
    return T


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
        if bool((self.len2 <= 1e-20).any()):  # the kernels divide by it
            bad = [n for n, v in zip(self.links, self.len2.tolist(), strict=True) if v <= 1e-20]
            raise CollisionModelError(f"the capsule(s) of {', '.join(bad)} have zero length; give a > 1e-10 m segment.")

    def pose(self, frames, link_frames: bool = True) -> dict[str, torch.Tensor]:
        """Region-major capsule geometry: end point ``A`` and axis ``D`` (3, K, B) in the base
        frame and, with ``link_frames`` (what :meth:`to_link` needs), link rotations ``R``
        (3, 3, K, B) and origins ``o`` (3, K, B)."""
        anchor = self.anchor.to(frames.rotation.device)
        R = frames.rotation[:, anchor]  # (B, K, 3, 3)
        o = frames.origin[:, anchor]  # (B, K, 3)
        X = torch.einsum("bkij,knj->bkni", R, self.ends.to(R)) + o[:, :, None, :]
        pose = {
            "A": X[:, :, 0].permute(2, 1, 0).contiguous(),
            "D": (X[:, :, 1] - X[:, :, 0]).permute(2, 1, 0).contiguous(),
        }
        if link_frames:
            pose["R"] = (R @ self.R_al.to(R)).permute(2, 3, 1, 0).contiguous()
            pose["o"] = (torch.einsum("bkij,kj->bki", R, self.p_al.to(R)) + o).permute(2, 1, 0).contiguous()
        return pose

    @staticmethod
    def to_link(pose, k: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """Base-frame points x (3, R, B) on the links of capsules k (R,) -> link frames."""
        k = k.to(x.device)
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
    gap = torch.sqrt(torch.where(ok, sq, 1.0))
    n = v / gap
    if not bool(ok.all()):  # intersecting axes: the primitive's fallback normal
        bad = ~ok
        ref = capsule_capsule(
            Capsule(_rows(a1.expand_as(v))[bad], _rows((a1 + d1).expand_as(v))[bad], r1.expand_as(sq)[bad]),
            Capsule(_rows(a2.expand_as(v))[bad], _rows((a2 + d2).expand_as(v))[bad], r2.expand_as(sq)[bad]),
        )
        n = _patch(n, bad, ref.normal)
        gap = torch.where(ok, gap, _dot(v, n))  # = |v|, with gradient = normal at v = 0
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


def _segment_box_parameter(al, dl, half):
    """Parameter t in [0, 1] of the point of the segment al + t dl (box frame) closest to the
    box |y_i| <= half_i: the exact minimiser of the convex, piecewise quadratic squared
    distance f(t) = |p(t) - clamp(p(t))|^2.

    The point is inside the slab of axis i for t in [lo_i, hi_i], so
    f'(t) / 2 = sum_i dl_i^2 (t - clamp(t, lo_i, hi_i)): piecewise linear, non-decreasing,
    with break points lo_i, hi_i. Its root is bracketed by the last break point with
    f' < 0 and the first with f' >= 0 (f' is linear in between; below or above all break
    points its slope is sum_i dl_i^2) and then clamped to [0, 1].
    """
    valid = dl.abs() > 1e-15
    inv = torch.where(valid, 1.0 / torch.where(valid, dl, 1.0), 0.0)  # axes with dl_i = 0:
    t1 = (half - al) * inv  # lo = hi = 0, weight 0
    t2 = (-half - al) * inv
    lo, hi = torch.minimum(t1, t2), torch.maximum(t1, t2)
    w = dl * dl
    # candidates: the break points, limited to [-1, 2] (every break point inside [-1, 2]
    # stays one, so f' is still linear between neighbouring candidates there; a root
    # outside [0, 1] only needs its side)
    T = torch.cat([lo, hi], dim=0).clamp(-1.0, 2.0)  # (6, ...)
    # f'(T_k) / 2 per candidate k and axis i, as one broadcast (6, 3, ...) expression
    Tk = T[:, None]
    fp = (w[None] * (Tk - torch.clamp(Tk, lo[None], hi[None]))).sum(1)  # (6, ...)
    neg = fp < 0
    # f' is non-decreasing in t: the last candidate with f' < 0 has the largest f' < 0,
    # the first with f' >= 0 the smallest f' >= 0
    t_l = torch.where(neg, T, -torch.inf).amax(0)
    f_l = torch.where(neg, fp, -torch.inf).amax(0)
    t_h = torch.where(neg, torch.inf, T).amin(0)  # always exists (f' >= 0 at t >= all hi)
    f_h = torch.where(neg, torch.inf, fp).amin(0)
    has_l = neg.any(0)
    has_h = ~neg.all(0)
    t_l, f_l = torch.where(has_l, t_l, 0.0), torch.where(has_l, f_l, -1.0)  # finite stand-ins
    t_h, f_h = torch.where(has_h, t_h, 0.0), torch.where(has_h, f_h, 1.0)
    interp = t_l - f_l * (t_h - t_l) / (f_h - f_l)  # f_h >= 0 > f_l: linear in between
    # beyond the candidates f' has slope sum w (if no break point was limited; if one was,
    # the root is beyond [-1, 2] and either formula lands on that side)
    W = w.sum(0)
    above, below = t_l - f_l / W, t_h - f_h / W
    return torch.where(has_l, torch.where(has_h, interp, above), below).clamp(0, 1)


def _segment_box_penetration(al, dl, half):
    """Penetration depth and direction of a segment meeting the box (box frame, (3, N)):
    min over the 12 facet normals u of box (+) (-segment) (+-e_i, +-unit(dl x e_i)) of
    max(u.a, u.b) + sum_i half_i |u_i| (as the primitive)."""
    z = torch.zeros_like(dl[0])
    crosses = torch.stack(
        [torch.stack([z, dl[2], -dl[1]]), torch.stack([-dl[2], z, dl[0]]), torch.stack([dl[1], -dl[0], z])], dim=1
    )  # (3 comp, 3 dir, N): dl x e_i
    eye = torch.eye(3, dtype=dl.dtype, device=dl.device)[:, :, None].expand_as(crosses)
    norm = crosses.pow(2).sum(0, keepdim=True).sqrt()
    ok = norm > 1e-12
    crosses = torch.where(ok, crosses / torch.where(ok, norm, 1.0), eye)
    U = torch.cat([eye, crosses], dim=1)
    U = torch.cat([U, -U], dim=1)  # (3, 12, N)
    bl = al + dl
    depth = torch.maximum((U * al[:, None]).sum(0), (U * bl[:, None]).sum(0))
    depth = depth + (U.abs() * half[:, None]).sum(0)
    depth, k = depth.min(0)
    u = U.gather(1, k[None, None].expand(3, 1, -1))[:, 0]
    return depth, u


def _signed_permutation(rot: torch.Tensor):
    """For rotations (R, 3, 3) that are all signed permutation matrices (axis-aligned boxes):
    (perm, sign, inv, sign_inv), each (3, R, 1), with R^T v = sign * v[perm] and
    R v = sign_inv * v[inv] per region (component-first layout); else None."""
    mag = rot.abs()
    if not bool(((mag < 1e-12) | ((mag - 1).abs() < 1e-12)).all()):
        return None
    if not bool(((mag > 0.5).sum(1) == 1).all()):
        return None
    perm = (mag > 0.5).to(torch.int64).argmax(1)  # (R, 3): for column i the row j
    sign = rot.gather(1, perm[:, None, :])[:, 0]  # (R, 3): R_{perm_i, i}
    inv = torch.argsort(perm, dim=1)  # R v = sign[inv] * v[inv]
    return perm.T[..., None], sign.T[..., None], inv.T[..., None], sign.gather(1, inv).T[..., None]


def _capsule_box_lean(a, d, r, center, rot, half, signed=None):
    """Capsule (a, d = b - a, r) vs static boxes: center (3, R, 1), rot (R, 3, 3) (box ->
    base), half (3, R, 1); ``signed`` from :func:`_signed_permutation` for axis-aligned
    boxes. Segment outside the box: the exact closest points
    (:func:`_segment_box_parameter`); axis meeting the box: distance = -(depth + r) with the
    exact translational penetration depth of the segment (:func:`_segment_box_penetration`)
    and the witness of the segment moved out of the box, as the primitive."""
    if signed is not None:
        perm, sign, inv, sign_inv = signed
        rotate_t = lambda v: v.gather(0, perm.expand_as(v)) * sign  # noqa: E731
        rotate = lambda v: v.gather(0, inv.expand_as(v)) * sign_inv  # noqa: E731
    else:
        rt = rot.permute(2, 1, 0)[..., None]  # (3 i, 3 j, R, 1): R_ji
        rb = rot.permute(1, 2, 0)[..., None]  # R_ij
        rotate_t = lambda v: (rt * v[None]).sum(1)  # noqa: E731
        rotate = lambda v: (rb * v[None]).sum(1)  # noqa: E731
    al = rotate_t(a - center)  # box frame: R^T (a - c)
    dl = rotate_t(d)
    t_star = _segment_box_parameter(al, dl, half)
    s = torch.addcmul(al, t_star, dl)
    x = torch.minimum(torch.maximum(s, -half), half)
    v = x - s
    sq = _dot(v, v)
    outside = sq > _TINY_SQ
    gap = torch.sqrt(torch.where(outside, sq, 1.0))
    n_l = v / gap
    if not bool(outside.all()):  # the capsule axis meets the box: penetration depth
        bad = ~outside
        h_in = half.expand_as(al)[:, bad]
        al_in, dl_in = al[:, bad], dl[:, bad]
        depth, u = _segment_box_penetration(al_in, dl_in, h_in)
        shifted = al_in - depth * u
        t_in = _segment_box_parameter(shifted[:, None], dl_in[:, None], h_in[:, None])[0]
        t_star = _patch(t_star, bad, t_in)
        n_l = _patch(n_l, bad, u.T)
        gap = _patch(gap, bad, -depth)
    n = rotate(n_l)  # R n_l, base frame
    dist = gap - r
    pa = torch.addcmul(torch.addcmul(a, t_star, d), r, n)
    pb = torch.addcmul(pa, dist, n)
    return dist, pa, pb, n


class _PairEvaluator:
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
        groups = {g: [] for g in self.GROUPS}
        for r, (ka, (kind, other)) in enumerate(regions):
            if kind not in self.KINDS:  # pragma: no cover - internal
                raise CollisionModelError(f"unknown body kind {kind}")
            if kind == "box" and _signed_permutation(other.rotation.to(F64).reshape(1, 3, 3)) is None:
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
                    _signed_permutation(rot) if g == "box" else None,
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

        def robot(group: str):  # the robot capsules of a region group: end, axis, radius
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
            dist, pa, pb, n = _capsule_capsule_lean(*joined)
            if link_frames:  # the other body of a moving pair moves: its own frame
                n_moving = self.counts["moving"]
                pb = torch.cat([caps.to_link(pose, ib, pb[:, :n_moving]), pb[:, n_moving:]], 1)
            parts.append((dist, pa, pb, n))
        else:
            for group, args in pairs.items():
                dist, pa, pb, n = _capsule_capsule_lean(*(t.to(A) for t in args))
                if group == "moving" and link_frames and not distance_only:
                    pb = caps.to_link(pose, ib, pb)  # the other body moves: its own frame
                parts.append((dist, pa, pb, n))
        for g, (center, rot, half, signed) in self.boxes.items():
            parts.append(
                _capsule_box_lean(
                    *robot(g),
                    center.to(A),
                    rot.to(A),
                    half.to(A),
                    None if signed is None else tuple(t.to(A) if t.is_floating_point() else t.to(dev) for t in signed),
                )
            )
        if self.counts["sphere"]:
            parts.append(
                _capsule_sphere_lean(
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
    :mod:`~geodesic_transfer.collision.self_collision`)."""
    model = model or load_collision_model()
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
    dist, *_ = _capsule_capsule_lean(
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


def _static_primitives(shape, T: torch.Tensor) -> list:
    """(kind, base-frame primitive) of each part of a static body at pose T (4, 4)."""
    return [(part.kind, part.in_frame(T.to(F64))) for part in body_parts(shape)]


class _PairProvider:
    """What the two providers share: evaluation by a :class:`_PairEvaluator` (``_eval``,
    None without regions) of regions ``_regions`` on ``capsules``, optionally through a
    :class:`SharedEvaluation` with other providers of the same arm."""

    arm: object
    capsules: ArmCapsules
    link_a: torch.Tensor
    link_b: torch.Tensor
    _regions: list
    _eval: _PairEvaluator | None
    _shared: tuple | None = None  # (SharedEvaluation, this provider's columns of its output)

    def _empty(self, q2: torch.Tensor) -> RegionDistances:
        z = q2.new_zeros(q2.shape[0], 0, 3)
        return RegionDistances(q2.new_zeros(q2.shape[0], 0), z, self.link_a, z, self.link_b, z, z, z)

    def distances(self, q: torch.Tensor, frames=None) -> RegionDistances:
        q2 = self.arm.check_configuration(q)
        if self._eval is None:
            return self._empty(q2)
        d, n, pa, pb = self._eval.evaluate(frames or self.arm.joint_frames(q2))
        return RegionDistances(d, n, self.link_a, pa, self.link_b, pb)

    def witnesses(self, q: torch.Tensor, frames=None) -> RegionDistances:
        """As :meth:`distances` with both points in the base frame (``position_a``,
        ``position_b``; ``point_a = point_b = None``): what the region metric needs. With
        ``frames`` given and a :class:`SharedEvaluation`, all its providers' regions are
        evaluated once for these frames."""
        q2 = self.arm.check_configuration(q)
        if self._eval is None:
            return self._empty(q2)
        if frames is not None and self._shared is not None:
            shared, columns = self._shared
            d, n, xa, xb = (t.index_select(1, columns) for t in shared.evaluate(frames))
        else:
            d, n, xa, xb = self._eval.evaluate(frames or self.arm.joint_frames(q2), link_frames=False)
        return RegionDistances(d, n, self.link_a, None, self.link_b, None, xa, xb)

    def witnesses_of(self, q: torch.Tensor, frames, columns: torch.Tensor) -> RegionDistances:
        """As :meth:`witnesses` for the output regions ``columns`` (ascending indices) only,
        each region's values as in the evaluation of all (the kernels are elementwise per
        region): the active set of a compactly supported barrier. The evaluator of a region
        set is built once and kept (the most recent 64 sets)."""
        q2 = self.arm.check_configuration(q)
        if self._eval is None or len(columns) == 0:
            return self._empty(q2).select(columns.new_zeros(0))
        key = tuple(columns.tolist())
        cache = self.__dict__.setdefault("_subsets", {})
        sub = cache.pop(key, None)
        if sub is None:
            if key[0] < 0 or key[-1] >= len(self._eval.order):
                raise CollisionModelError(f"witnesses_of: columns out of range ({self.num_regions} regions).")
            sub = _PairEvaluator(self.capsules, [self._regions[self._eval.order[r]] for r in key])
            sub = (sub, torch.argsort(torch.tensor(sub.order, dtype=torch.long)))
            if len(cache) >= 64:
                cache.pop(next(iter(cache)))
        cache[key] = sub  # most recently used last
        evaluator, position = sub
        d, n, xa, xb = evaluator.evaluate(frames or self.arm.joint_frames(q2), link_frames=False)
        if not bool((position == torch.arange(len(key))).all()):
            d, n, xa, xb = (t.index_select(1, position.to(t.device)) for t in (d, n, xa, xb))
        columns = columns.to(self.link_a.device)
        return RegionDistances(d, n, self.link_a[columns], None, self.link_b[columns], None, xa, xb)

    def signed_distances(self, q: torch.Tensor, frames=None) -> torch.Tensor:
        """Only the signed distances (B, R): cheaper, for checks and scores."""
        q2 = self.arm.check_configuration(q)
        if self._eval is None:
            return q2.new_zeros(q2.shape[0], 0)
        # FK of q itself (not of the reshaped q2): inside shared_kinematics, the checks of one
        # tensor (self collision, obstacles) share one FK pass and, with a SharedEvaluation,
        # one evaluation of all their regions (the same values)
        frames = frames or self.arm.joint_frames(q)
        if self._shared is not None and in_shared_kinematics():
            shared, columns = self._shared
            return shared.signed_distances(frames).index_select(1, columns)
        return self._eval.evaluate(frames, distance_only=True)

    def distances_of(self, q: torch.Tensor, regions: torch.Tensor) -> torch.Tensor:
        """The signed distance (M,) of region ``regions[m]`` at ``q[m]``, each region
        evaluated alone (the same values as :meth:`signed_distances`, a fraction of the work
        when few regions are asked for: the guard's suspects)."""
        q2 = self.arm.check_configuration(q)
        out = q2.new_empty(q2.shape[0])
        alone = self.__dict__.setdefault("_alone", {})  # region -> its evaluator by itself
        for r in regions.unique().tolist():
            if self._eval is None or not 0 <= r < len(self._eval.order):
                raise CollisionModelError(f"distances_of: region {r} out of range ({self.num_regions} regions).")
            rows = torch.nonzero(regions == r).flatten()
            if r not in alone:  # r is an output column: the evaluator's order names its region
                alone[r] = _PairEvaluator(self.capsules, [self._regions[self._eval.order[r]]])
            out[rows] = alone[r].evaluate(self.arm.joint_frames(q2[rows]), distance_only=True)[:, 0]
        return out


class SharedEvaluation:
    """One batched evaluation of the regions of several providers of the same arm (e.g. self
    collision and obstacles): their capsules are posed once and each primitive kernel runs
    once over all their regions (the robot's platform boxes and a table share one box
    kernel). Created by :func:`share_evaluation`; the last result is kept for the frames
    object it was computed for, so the metric terms of one energy evaluation (which share
    one forward-kinematics pass) share it too."""

    def __init__(self, providers):
        providers = [p for p in providers if p is not None and p._eval is not None]
        arms = {id(p.arm) for p in providers}
        if len(arms) > 1:
            raise CollisionModelError("share_evaluation: the providers belong to different arm objects.")
        links: list[str] = []
        for p in providers:
            links += [n for n in p.capsules.links if n not in links]
        self.providers = tuple(providers)
        self.capsules = ArmCapsules(providers[0].arm, providers[0].model, links) if providers else None
        index = {n: i for i, n in enumerate(links)}
        regions, offsets = [], []
        for p in providers:
            offsets.append(len(regions))
            remap = [index[n] for n in p.capsules.links]
            for ka, (kind, other) in p._regions:
                regions.append((remap[ka], (kind, remap[other] if kind == "moving" else other)))
        self._eval = _PairEvaluator(self.capsules, regions) if regions else None
        position = torch.empty(len(regions), dtype=torch.long)
        if regions:
            position[torch.tensor(self._eval.order)] = torch.arange(len(regions))
        self.columns = [
            position[offset + torch.tensor(p._eval.order)] for p, offset in zip(providers, offsets, strict=True)
        ]
        self._last = None
        self._last_distances = None

    def evaluate(self, frames):
        """(distance, normal, position_a, position_b) of all regions, base frame. The result
        is kept for the frames object it was computed for, until the next call or, inside a
        :func:`~geodesic_transfer.robot.kinematics_cache.shared_kinematics` block, until the block ends
        (so no autograd graph outlives the energy evaluation that built it)."""
        if self._last is None or self._last[0] is not frames:
            self._last = (frames, self._eval.evaluate(frames, link_frames=False))
            forget_at_block_exit(self._forget)
        return self._last[1]

    def signed_distances(self, frames) -> torch.Tensor:
        """The distances (B, R) of all regions, kept for ``frames`` until the enclosing
        :func:`~geodesic_transfer.robot.kinematics_cache.shared_kinematics` block ends."""
        if self._last_distances is None or self._last_distances[0] is not frames:
            distances = self._eval.evaluate(frames, distance_only=True)
            if not forget_at_block_exit(self._forget):
                return distances
            self._last_distances = (frames, distances)
        return self._last_distances[1]

    def _forget(self) -> None:
        self._last = None
        self._last_distances = None


def share_evaluation(*providers) -> SharedEvaluation:
    """Let ``providers`` (of one arm; None entries are skipped) evaluate their regions
    together in :meth:`_PairProvider.witnesses`. Values are unchanged. With fewer than two
    providers with regions there is nothing to share and nothing is attached."""
    shared = SharedEvaluation(providers)
    if len(shared.providers) >= 2:
        for provider, columns in zip(shared.providers, shared.columns, strict=True):
            provider._shared = (shared, columns)
    return shared


class SelfCollisionProvider(_PairProvider):
    """Self-collision distances of one arm: one region per kept pair of ``model`` (per part
    of a compound body). ``pairs[r]``, ``region_parts[r]`` and ``region_names[r]`` describe
    region r.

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
        if model.robot != arm.robot:
            raise CollisionModelError(f"collision model is for robot '{model.robot}', the arm is {arm.name}")
        self.pairs = model.self_pairs(arm.arm)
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
        regions, region_pairs = [], []
        for p in self.pairs:
            if p.link_b in moving:
                regions.append((k[p.link_a], ("moving", k[p.link_b])))
                region_pairs.append((p, None))
            else:
                parts = _static_primitives(model.body(p.link_b), static_pose[p.link_b])
                for j, prim in enumerate(parts):
                    regions.append((k[p.link_a], prim))
                    region_pairs.append((p, j if len(parts) > 1 else None))
        self._regions = regions
        self._eval = _PairEvaluator(self.capsules, regions)
        # regions come in the evaluator's group order (moving bodies, static capsules, boxes);
        # a compound body (e.g. the platform) gives one region per part
        region_pairs = [region_pairs[r] for r in self._eval.order]
        self.pairs = tuple(p for p, _ in region_pairs)
        self.region_parts = tuple(j for _, j in region_pairs)
        self.num_regions = len(self.pairs)
        self.link_a = torch.tensor([arm.link_index(p.link_a) for p in self.pairs], dtype=torch.long)
        self.link_b = torch.tensor(
            [arm.link_index(p.link_b) if p.link_b in moving else -1 for p in self.pairs],
            dtype=torch.long,
        )
        self.region_names = tuple(f"{p.link_a}|{p.link_b}" + ("" if j is None else f"#{j}") for p, j in region_pairs)


class ObstacleProvider(_PairProvider):
    """Obstacle distances of one arm: one region per (moving arm link, obstacle).

    Args:
        arm: RobotArm.
        model: CollisionModel (default: :func:`load_collision_model`).
        obstacles: obstacle objects (:mod:`~geodesic_transfer.collision.obstacles`) or
            config mappings, in the world frame (URDF root link).
        links: the arm links checked (default: every moving link with a collision body).

    Regions are grouped by obstacle type (capsules, boxes, spheres), obstacle-major within a
    type; ``region_links`` / ``region_obstacles`` / ``region_names`` say which is which.
    """

    kind = "obstacle"

    def __init__(self, arm, model=None, obstacles=(), links=None):
        model = model or load_collision_model()
        if model.robot != arm.robot:
            raise CollisionModelError(f"collision model is for robot '{model.robot}', the arm is {arm.name}")
        self.arm = arm
        self.model = model
        self.obstacles = as_obstacles(obstacles)
        if links is None:
            links = [n for n in arm.moving_links() if n in model.bodies]
        if isinstance(links, str):
            raise CollisionModelError(
                f"links must be a list of link names; got the string {links!r}: pass [{links!r}]."
            )
        self.links = tuple(links)
        self.capsules = ArmCapsules(arm, model, self.links)
        T_bw = base_from_world(arm)
        regions = []
        for ob in self.obstacles:
            prim = ob.primitive(T_bw)
            for k in range(len(self.links)):
                regions.append((k, (ob.kind, prim)))
        self.num_regions = len(regions)
        self._regions = regions
        self._eval = _PairEvaluator(self.capsules, regions) if regions else None
        order = self._eval.order if regions else []
        # output region r: link region_links[r] against obstacle region_obstacles[r]
        self.region_obstacles = tuple(r // len(self.links) for r in order)
        self.region_links = tuple(self.links[r % len(self.links)] for r in order)
        self.link_a = torch.tensor([arm.link_index(n) for n in self.region_links], dtype=torch.long)
        self.link_b = torch.full((self.num_regions,), -1, dtype=torch.long)
        self.region_names = tuple(
            f"{n}|{self.obstacles[o].name or f'obstacle[{o}]'}"
            for n, o in zip(self.region_links, self.region_obstacles, strict=True)
        )
