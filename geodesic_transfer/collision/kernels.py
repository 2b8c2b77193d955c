"""The closed forms of the collision distances, one implementation each.

Two layouts share them. *Rows* (``..., 3``: the last axis holds a vector's components) serve
the validated public functions of :mod:`~geodesic_transfer.collision.primitives`. *Regions*
(component-first, region-major: vectors ``(3, R, B)``, scalars ``(R, B)`` for R regions and B
configurations; region constants ``(R, 1)`` / ``(3, R, 1)``) serve the distance providers: every
vector operation is one torch call on contiguous memory, a dot product is ``(u * v).sum(0)``
and gathering the regions' capsules copies whole rows.

The closed forms: Ericson's segment-segment parameters (:func:`segment_segment_parameters`,
from the dot products, so both layouts call it), the point-segment projection, the exact
minimiser of the convex, piecewise quadratic segment-box squared distance
(:func:`segment_box_parameter`) and the exact translational penetration depth of a segment
into a box (:func:`segment_box_penetration`); the rows versions transpose into them. The rare
degenerate cases of the region kernels (intersecting axes, a capsule axis inside a box, a
sphere centre on an axis) are evaluated by the rows kernels on just those elements. Tests
check the region kernels against the primitives, which are checked against coal.
"""

from __future__ import annotations

import torch

# squared lengths (m^2) below this count as zero: segments shorter than 1e-12 m are points
TINY_SQ = 1e-24
# relative threshold on (a e - b^2) / (a e) = sin^2(angle) below which segments are parallel
PARALLEL_SIN2 = 1e-14


# --------------------------------------------------------------------------- rows


def dot(u: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    # einsum lowers to a batched matmul: ~3x faster than (u * v).sum(-1) over a size-3 dim
    return torch.einsum("...i,...i->...", u, v)


def safe_norm(v: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(|v|, |v|^2 > tiny)`` with a zero (not NaN) gradient where ``v == 0``."""
    sq = dot(v, v)
    ok = sq > TINY_SQ
    return torch.where(ok, torch.sqrt(torch.where(ok, sq, 1.0)), 0.0), ok


def any_perpendicular(v: torch.Tensor) -> torch.Tensor:
    """A unit vector perpendicular to ``v`` (``e_z`` where ``v == 0``)."""
    ex = torch.zeros_like(v)
    ex[..., 0] = 1.0
    ey = torch.zeros_like(v)
    ey[..., 1] = 1.0
    ez = torch.zeros_like(v)
    ez[..., 2] = 1.0
    # cross with the world axis least aligned with v
    axis = torch.where((v[..., 0].abs() <= v[..., 1].abs()).unsqueeze(-1), ex, ey)
    axis = torch.where(
        (v[..., 2].abs() < torch.minimum(v[..., 0].abs(), v[..., 1].abs())).unsqueeze(-1),
        ez,
        axis,
    )
    w = torch.linalg.cross(v, axis)
    n, ok = safe_norm(w)
    return torch.where(ok.unsqueeze(-1), w / torch.where(ok, n, 1.0).unsqueeze(-1), ez)


def normalize(v: torch.Tensor, fallback: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(v / |v|, |v|)``; ``fallback`` (a unit vector) where ``v`` is (nearly) zero."""
    n, ok = safe_norm(v)
    unit = v / torch.where(ok, n, 1.0).unsqueeze(-1)
    return torch.where(ok.unsqueeze(-1), unit, fallback), n


def closest_point_segment(p: torch.Tensor, a: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
    """Parameter ``t in [0, 1]`` of the point of ``a + t d`` closest to ``p``.

    ``t = clamp((p - a) . d / (d . d), 0, 1)``; ``t = 0`` for a zero-length segment.
    """
    dd = dot(d, d)
    ok = dd > TINY_SQ
    t = dot(p - a, d) / torch.where(ok, dd, 1.0)
    return torch.where(ok, t.clamp(0.0, 1.0), 0.0)


def segment_segment_parameters(a, b, c, e, f, a_safe=None, e_safe=None):
    """Ericson's closed form (Real-Time Collision Detection, 5.1.9) from the dot products
    ``a = d1.d1, b = d1.d2, c = d1.r, e = d2.d2, f = d2.r`` (``r = p1 - p2``), in any layout:
    the line-line optimum ``s = (b f - c e) / (a e - b^2)`` clamped to ``[0, 1]``,
    ``t = (b s + f) / e``; when ``t`` leaves ``[0, 1]`` it is clamped and ``s`` recomputed as
    the optimum for that ``t``. Parallel segments (``a e - b^2 <= 1e-14 a e``) start from
    ``s = 0``. ``a_safe``, ``e_safe``: ``a``, ``e`` with zero lengths replaced by 1 (the
    divisors; default ``a``, ``e``, for segments known to have a length)."""
    a_safe = a if a_safe is None else a_safe
    e_safe = e if e_safe is None else e_safe
    denom = a * e - b * b
    nonpar = denom > PARALLEL_SIN2 * a_safe * e_safe
    s = torch.where(nonpar, ((b * f - c * e) / torch.where(nonpar, denom, 1.0)).clamp(0, 1), 0.0)
    t = (b * s + f) / e_safe
    s = torch.where(t < 0, (-c / a_safe).clamp(0, 1), torch.where(t > 1, ((b - c) / a_safe).clamp(0, 1), s))
    return s, t.clamp(0, 1)


def closest_segment_segment(
    p1: torch.Tensor, d1: torch.Tensor, p2: torch.Tensor, d2: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Parameters ``(s, t)`` in ``[0, 1]^2`` minimising ``|p1 + s d1 - p2 - t d2|``.

    Closed form of Ericson (Real-Time Collision Detection, 5.1.9): the line-line
    optimum ``s = (b f - c e) / (a e - b^2)`` clamped to ``[0, 1]``, ``t = (b s + f) / e``;
    when ``t`` leaves ``[0, 1]`` it is clamped and ``s`` recomputed as the optimum for that
    ``t``. Parallel segments (``a e - b^2 <= 1e-14 a e``) start from ``s = 0`` (every ``s`` is
    optimal on the line, the clamping picks a closest pair); zero-length segments
    reduce to point-segment problems. Here ``a = d1.d1, e = d2.d2, b = d1.d2,
    c = d1.r, f = d2.r, r = p1 - p2``.
    """
    r = p1 - p2
    a = dot(d1, d1)
    e = dot(d2, d2)
    b = dot(d1, d2)
    c = dot(d1, r)
    f = dot(d2, r)
    deg1 = a <= TINY_SQ
    deg2 = e <= TINY_SQ
    a_s = torch.where(deg1, 1.0, a)
    e_s = torch.where(deg2, 1.0, e)
    s, t = segment_segment_parameters(a, b, c, e, f, a_s, e_s)
    s_t0 = (-c / a_s).clamp(0.0, 1.0)
    # degenerate segments
    s = torch.where(deg2, s_t0, s)
    t = torch.where(deg2, 0.0, t)
    t = torch.where(deg1, torch.where(deg2, 0.0, (f / e_s).clamp(0.0, 1.0)), t)
    s = torch.where(deg1, 0.0, s)
    return s, t


def segment_box_closest(
    a: torch.Tensor, b: torch.Tensor, h: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Closest points between segment ``a-b`` and the box ``|y_i| <= h_i`` (box frame, rows
    (N, 3)): the exact minimiser :func:`segment_box_parameter`. Returns ``(s, x, sq)``: the
    point on the segment, the point of the box (``x = clamp(s, -h, h)``) and ``|s - x|^2``."""
    d = b - a
    point = (d.abs() <= 1e-15).all(-1, keepdim=True)  # a zero-length segment: t = 0
    d_safe = torch.where(point, 1.0, d)
    t = segment_box_parameter(a.movedim(-1, 0), d_safe.movedim(-1, 0), h.movedim(-1, 0))
    t = torch.where(point.squeeze(-1), 0.0, t)
    s = a + t.unsqueeze(-1) * d
    x = torch.minimum(torch.maximum(s, -h), h)
    e = s - x
    return s, x, dot(e, e)


def segment_box_penetration_rows(a: torch.Tensor, b: torch.Tensor, h: torch.Tensor):
    """:func:`segment_box_penetration` of rows (N, 3): ``(depth (N,), u (N, 3))``."""
    depth, u = segment_box_penetration(a.T, (b - a).T, h.T)
    return depth, u.T


def capsule_capsule_rows(
    a1: torch.Tensor, b1: torch.Tensor, r1: torch.Tensor, a2: torch.Tensor, b2: torch.Tensor, r2: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Signed distance of capsules given as rows (..., 3) / (...) of one dtype and shape:
    ``(distance, point_a, point_b, normal)`` (see ``primitives.capsule_capsule``)."""
    d1, d2 = b1 - a1, b2 - a2
    s, t = closest_segment_segment(a1, d1, a2, d2)
    p = a1 + s.unsqueeze(-1) * d1
    q = a2 + t.unsqueeze(-1) * d2
    fallback, _ = normalize(
        torch.linalg.cross(d1, d2),
        any_perpendicular(torch.where((dot(d1, d1) > TINY_SQ).unsqueeze(-1), d1, d2)),
    )
    n, _ = normalize(q - p, fallback)
    gap = dot(q - p, n)  # = |q - p|; gradient = normal (not 0) where the axes intersect
    return gap - r1 - r2, p + r1.unsqueeze(-1) * n, q - r2.unsqueeze(-1) * n, n


def capsule_sphere_rows(
    a: torch.Tensor, b: torch.Tensor, rc: torch.Tensor, m: torch.Tensor, rs: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Signed distance of a capsule and a sphere given as rows (..., 3) / (...):
    ``(distance, point_a, point_b, normal)`` (see ``primitives.capsule_sphere``)."""
    d = b - a
    p = a + closest_point_segment(m, a, d).unsqueeze(-1) * d
    n, _ = normalize(m - p, any_perpendicular(d))
    gap = dot(m - p, n)  # = |m - p|; gradient = normal (not 0) where m is on the axis
    return gap - rc - rs, p + rc.unsqueeze(-1) * n, m - rs.unsqueeze(-1) * n, n


# --------------------------------------------------------------------------- regions


def dot0(u: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Dot product over the first (component) axis."""
    return (u * v).sum(0)


def rows(t: torch.Tensor) -> torch.Tensor:
    """(3, R, B) -> (R, B, 3)."""
    return t.permute(1, 2, 0)


def patch(base: torch.Tensor, mask: torch.Tensor, values: torch.Tensor) -> torch.Tensor:
    """Replace the (R, B) entries of ``mask`` in ``base`` ((R, B) or (3, R, B)) by ``values``."""
    idx = torch.nonzero(mask, as_tuple=True)
    if base.dim() == 2:
        return base.index_put(idx, values)
    return rows(base).index_put(idx, values).permute(2, 0, 1)


def capsule_capsule_regions(
    a1: torch.Tensor,
    d1: torch.Tensor,
    r1: torch.Tensor,
    aa: torch.Tensor,
    a2: torch.Tensor,
    d2: torch.Tensor,
    r2: torch.Tensor,
    ee: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Capsules (a1, d1 = b1 - a1, r1) vs (a2, d2, r2), with aa = |d1|^2 > 0 and
    ee = |d2|^2 > 0 given (rigid segments have constant lengths)."""
    r = a1 - a2
    b, c, f = dot0(d1, d2), dot0(d1, r), dot0(d2, r)
    s, t = segment_segment_parameters(aa, b, c, ee, f)
    p = torch.addcmul(a1, s, d1)
    q = torch.addcmul(a2, t, d2)
    v = q - p
    sq = dot0(v, v)
    ok = sq > TINY_SQ
    gap = torch.sqrt(torch.where(ok, sq, 1.0))
    n = v / gap
    if not bool(ok.all()):  # intersecting axes: the primitive's fallback normal
        bad = ~ok
        *_, normal = capsule_capsule_rows(
            rows(a1.expand_as(v))[bad],
            rows((a1 + d1).expand_as(v))[bad],
            r1.expand_as(sq)[bad],
            rows(a2.expand_as(v))[bad],
            rows((a2 + d2).expand_as(v))[bad],
            r2.expand_as(sq)[bad],
        )
        n = patch(n, bad, normal)
        gap = torch.where(ok, gap, dot0(v, n))  # = |v|, with gradient = normal at v = 0
    return gap - r1 - r2, torch.addcmul(p, r1, n), torch.addcmul(q, -r2, n), n


def capsule_sphere_regions(
    a: torch.Tensor, d: torch.Tensor, r: torch.Tensor, aa: torch.Tensor, m: torch.Tensor, rs: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    t = (dot0(m - a, d) / aa).clamp(0, 1)
    p = torch.addcmul(a, t, d)
    v = m - p
    sq = dot0(v, v)
    ok = sq > TINY_SQ
    n = v / torch.sqrt(torch.where(ok, sq, 1.0))
    if not bool(ok.all()):
        bad = ~ok
        *_, normal = capsule_sphere_rows(
            rows(a)[bad], rows(a + d)[bad], r.expand_as(sq)[bad], rows(m.expand_as(v))[bad], rs.expand_as(sq)[bad]
        )
        n = patch(n, bad, normal)
    gap = dot0(v, n)
    return gap - r - rs, torch.addcmul(p, r, n), torch.addcmul(m, -rs, n), n


def segment_box_parameter(al, dl, half):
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


def segment_box_penetration(al, dl, half):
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


def signed_permutation(rot: torch.Tensor):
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


def capsule_box_regions(
    a: torch.Tensor,
    d: torch.Tensor,
    r: torch.Tensor,
    center: torch.Tensor,
    rot: torch.Tensor,
    half: torch.Tensor,
    signed: tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor] | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Capsule (a, d = b - a, r) vs static boxes: center (3, R, 1), rot (R, 3, 3) (box ->
    base), half (3, R, 1); ``signed`` from :func:`signed_permutation` for axis-aligned
    boxes. Segment outside the box: the exact closest points
    (:func:`segment_box_parameter`); axis meeting the box: distance = -(depth + r) with the
    exact translational penetration depth of the segment (:func:`segment_box_penetration`)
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
    t_star = segment_box_parameter(al, dl, half)
    s = torch.addcmul(al, t_star, dl)
    x = torch.minimum(torch.maximum(s, -half), half)
    v = x - s
    sq = dot0(v, v)
    outside = sq > TINY_SQ
    gap = torch.sqrt(torch.where(outside, sq, 1.0))
    n_l = v / gap
    if not bool(outside.all()):  # the capsule axis meets the box: penetration depth
        bad = ~outside
        h_in = half.expand_as(al)[:, bad]
        al_in, dl_in = al[:, bad], dl[:, bad]
        depth, u = segment_box_penetration(al_in, dl_in, h_in)
        shifted = al_in - depth * u
        t_in = segment_box_parameter(shifted[:, None], dl_in[:, None], h_in[:, None])[0]
        t_star = patch(t_star, bad, t_in)
        n_l = patch(n_l, bad, u.T)
        gap = patch(gap, bad, -depth)
    n = rotate(n_l)  # R n_l, base frame
    dist = gap - r
    pa = torch.addcmul(torch.addcmul(a, t_star, d), r, n)
    pb = torch.addcmul(pa, dist, n)
    return dist, pa, pb, n
