"""Batched, differentiable signed distances between collision primitives (torch).

All lengths are in metres. Every shape holds tensors with arbitrary leading batch
dimensions ``...``; a pair function broadcasts the batch dimensions of its two shapes
against each other, so e.g. ``(20, 1)`` robot capsules against ``(1, 64)`` obstacles
gives ``(20, 64)`` results. There are no Python loops over the batch.

Shapes
------
* :class:`Sphere`   ``{x : |x - c| <= r}``
* :class:`Capsule`  ``{x : dist(x, [a, b]) <= r}``, the segment ``a-b`` swept by a ball
  of radius ``r`` (``a == b`` is allowed and gives a sphere).
* :class:`Box`      ``{c + R y : |y_i| <= h_i}``; ``R`` maps box coordinates to world
  coordinates, ``h`` are the half sizes.
* :class:`HalfSpace` ``{x : n . x - offset <= 0}`` with unit outward normal ``n``.

Conventions of :class:`DistanceResult` (identical to coal's ``DistanceResult``)
--------------------------------------------------------------------------------
* ``distance`` is signed: ``> 0`` separated (Euclidean gap), ``< 0`` penetrating
  (minus the penetration depth = length of the smallest translation that separates
  the two shapes), ``0`` touching.
* ``normal`` is the unit vector along which *shape b* must be translated to increase
  ``distance`` fastest; equivalently ``d distance / d(translation of b) = normal`` and
  ``d distance / d(translation of a) = -normal``. For separated shapes it points from
  ``point_a`` towards ``point_b``; it is continuous through contact (it does not flip
  when ``distance`` changes sign). The first shape is the robot (capsule), so
  ``normal`` points from the robot towards the obstacle, and the robot moves away from
  the obstacle along ``-normal``.
* ``point_a`` lies on the surface of shape a (for a capsule: the closest point on the
  robot, or for penetration its deepest point along ``normal``), ``point_b`` on the
  surface of shape b, and ``point_b = point_a + distance * normal`` for both signs.

Numerics: the computation runs in float64 whatever the input dtype and the outputs are
cast back to the inputs' (promoted) floating dtype. The functions are differentiable
with torch autograd (first and, piecewise, second order); norms are guarded so that no
NaN gradients appear at zero lengths. Closest-point parameters are computed in closed
form (no iterations), so results are exact up to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from geodesic_transfer.errors import CollisionModelError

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

_WORK = torch.float64
# squared lengths (m^2) below this count as zero: segments shorter than 1e-12 m are points
_TINY_SQ = 1e-24
# relative threshold on (a e - b^2) / (a e) = sin^2(angle) below which segments are parallel
_PARALLEL_SIN2 = 1e-14
# tolerance on |n| - 1 and R^T R - I
_ORTHO_TOL = 1e-5


# --------------------------------------------------------------------------- shapes


def _as_float_tensor(value, name: str, like: torch.Tensor | None = None) -> torch.Tensor:
    if isinstance(value, torch.Tensor):
        if not (value.is_floating_point()):
            value = value.to(like.dtype if like is not None else _WORK)
        return value
    try:
        if like is not None:
            return torch.as_tensor(value, dtype=like.dtype, device=like.device)
        return torch.as_tensor(value, dtype=_WORK)
    except (TypeError, ValueError, RuntimeError) as exc:
        raise CollisionModelError(
            f"{name} must be a tensor or a number/sequence of numbers (metres), got "
            f"{type(value).__name__}; pass a torch.Tensor of floats."
        ) from exc


def _check_last(t: torch.Tensor, name: str, tail: tuple[int, ...], what: str) -> None:
    if tuple(t.shape[t.dim() - len(tail) :]) != tail:
        dims = ", ".join(str(s) for s in tail)
        raise CollisionModelError(
            f"{name} must have shape (..., {dims}) ({what}), got {tuple(t.shape)}; "
            f"reshape or stack it so that the trailing dimensions are ({dims})."
        )


def _check_finite(t: torch.Tensor, name: str) -> None:
    if not bool(torch.isfinite(t).all()):
        raise CollisionModelError(
            f"{name} contains NaN or inf values; only finite values are allowed. "
            "Check the pose/size computation that produced it."
        )


def _check_positive(t: torch.Tensor, name: str, example: str) -> None:
    if t.numel() and not bool((t > 0).all()):
        raise CollisionModelError(
            f"{name} must be > 0 m everywhere, got a minimum of {float(t.min()):.6g} m; "
            f"only strictly positive sizes in metres are allowed. Pass a positive value "
            f"(e.g. {example}); model a zero-size obstacle as a small positive one."
        )


def _check_broadcast(name: str, *shapes: torch.Size) -> torch.Size:
    try:
        return torch.broadcast_shapes(*shapes)
    except RuntimeError as exc:
        shown = ", ".join(str(tuple(s)) for s in shapes)
        raise CollisionModelError(
            f"{name}: batch shapes {shown} do not broadcast; leading (batch) dimensions "
            "must be equal or 1 (numpy broadcasting rules). Reshape or unsqueeze the "
            "tensors so their batch dimensions line up."
        ) from exc


@dataclass(frozen=True)
class Sphere:
    """Ball ``{x : |x - center| <= radius}``.

    Attributes:
        center: ``(..., 3)`` centre in metres.
        radius: ``(...)`` radius in metres, ``> 0`` (broadcast against ``center[..., 0]``).
    """

    center: torch.Tensor
    radius: torch.Tensor

    def __post_init__(self) -> None:
        center = _as_float_tensor(self.center, "Sphere.center")
        radius = _as_float_tensor(self.radius, "Sphere.radius", center)
        _check_last(center, "Sphere.center", (3,), "x, y, z in metres")
        _check_broadcast("Sphere", center.shape[:-1], radius.shape)
        _check_finite(center, "Sphere.center")
        _check_finite(radius, "Sphere.radius")
        _check_positive(radius, "Sphere.radius", "0.05")
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "radius", radius)


@dataclass(frozen=True)
class Capsule:
    """Segment ``a-b`` swept by a ball: ``{x : min_{t in [0,1]} |x - a - t (b - a)| <= radius}``.

    Attributes:
        a: ``(..., 3)`` first end point of the axis segment, metres.
        b: ``(..., 3)`` second end point, metres (``a == b`` gives a sphere).
        radius: ``(...)`` radius in metres, ``> 0``.
    """

    a: torch.Tensor
    b: torch.Tensor
    radius: torch.Tensor

    def __post_init__(self) -> None:
        a = _as_float_tensor(self.a, "Capsule.a")
        b = _as_float_tensor(self.b, "Capsule.b", a)
        radius = _as_float_tensor(self.radius, "Capsule.radius", a)
        _check_last(a, "Capsule.a", (3,), "x, y, z in metres")
        _check_last(b, "Capsule.b", (3,), "x, y, z in metres")
        _check_broadcast("Capsule", a.shape[:-1], b.shape[:-1], radius.shape)
        for t, n in ((a, "Capsule.a"), (b, "Capsule.b"), (radius, "Capsule.radius")):
            _check_finite(t, n)
        _check_positive(radius, "Capsule.radius", "0.05")
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "radius", radius)


@dataclass(frozen=True)
class Box:
    """Oriented box ``{center + rotation @ y : |y_i| <= half_size_i}``.

    Attributes:
        center: ``(..., 3)`` centre in metres.
        rotation: ``(..., 3, 3)`` rotation matrix (box frame -> world, columns are the
            box axes), orthonormal with determinant +1.
        half_size: ``(..., 3)`` half extents along the box axes, metres, ``> 0``
            (coal's ``Box`` takes the full sizes ``2 * half_size``).
    """

    center: torch.Tensor
    rotation: torch.Tensor
    half_size: torch.Tensor

    def __post_init__(self) -> None:
        center = _as_float_tensor(self.center, "Box.center")
        rotation = _as_float_tensor(self.rotation, "Box.rotation", center)
        half = _as_float_tensor(self.half_size, "Box.half_size", center)
        _check_last(center, "Box.center", (3,), "x, y, z in metres")
        _check_last(rotation, "Box.rotation", (3, 3), "a rotation matrix")
        _check_last(half, "Box.half_size", (3,), "half extents in metres")
        _check_broadcast("Box", center.shape[:-1], rotation.shape[:-2], half.shape[:-1])
        for t, n in ((center, "Box.center"), (rotation, "Box.rotation"), (half, "Box.half_size")):
            _check_finite(t, n)
        _check_positive(half, "Box.half_size", "[0.1, 0.2, 0.3]")
        r = rotation.detach().to(_WORK)
        err = (r.transpose(-1, -2) @ r - torch.eye(3, dtype=_WORK, device=r.device)).abs()
        # det as the triple product of the columns (torch.linalg.det is ~1000x slower here)
        det = _dot(r[..., 0], torch.linalg.cross(r[..., 1], r[..., 2]))
        if r.numel() and (float(err.max()) > _ORTHO_TOL or bool((det <= 0).any())):
            raise CollisionModelError(
                f"Box.rotation must be a proper rotation matrix (R^T R = I within "
                f"{_ORTHO_TOL:g}, det R = +1), got max |R^T R - I| = {float(err.max()):.3g} "
                f"and min det = {float(det.min()):.3g}; orthonormalise it (e.g. build it "
                "from a unit quaternion) and make sure it is not a reflection."
            )
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "rotation", rotation)
        object.__setattr__(self, "half_size", half)


@dataclass(frozen=True)
class HalfSpace:
    """Half space ``{x : normal . x - offset <= 0}`` (same as coal's ``Halfspace(n, d)``).

    Attributes:
        normal: ``(..., 3)`` unit outward normal (points out of the solid region).
        offset: ``(...)`` signed distance of the boundary plane from the origin along
            ``normal``, metres.
    """

    normal: torch.Tensor
    offset: torch.Tensor

    def __post_init__(self) -> None:
        normal = _as_float_tensor(self.normal, "HalfSpace.normal")
        offset = _as_float_tensor(self.offset, "HalfSpace.offset", normal)
        _check_last(normal, "HalfSpace.normal", (3,), "a unit vector")
        _check_broadcast("HalfSpace", normal.shape[:-1], offset.shape)
        _check_finite(normal, "HalfSpace.normal")
        _check_finite(offset, "HalfSpace.offset")
        if normal.numel():
            dev = float((normal.detach().to(_WORK).norm(dim=-1) - 1.0).abs().max())
            if dev > _ORTHO_TOL:
                raise CollisionModelError(
                    f"HalfSpace.normal must be a unit vector (| |n| - 1 | <= {_ORTHO_TOL:g}), "
                    f"got a deviation of {dev:.3g}; divide it by its norm "
                    "(n / n.norm(dim=-1, keepdim=True)) and scale the offset accordingly."
                )
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "offset", offset)


@dataclass(frozen=True)
class DistanceResult:
    """Signed distance between shape a and shape b (see the module docstring).

    Attributes:
        distance: ``(...)`` signed distance in metres, negative when penetrating.
        point_a: ``(..., 3)`` witness point on the surface of shape a (the robot).
        point_b: ``(..., 3)`` witness point on the surface of shape b;
            ``point_b = point_a + distance * normal``.
        normal: ``(..., 3)`` unit gradient of ``distance`` w.r.t. translating shape b
            (from a towards b when separated; continuous through contact).
    """

    distance: torch.Tensor
    point_a: torch.Tensor
    point_b: torch.Tensor
    normal: torch.Tensor


# --------------------------------------------------------------------------- helpers


def _out_dtype(*tensors: torch.Tensor) -> torch.dtype:
    dtype = tensors[0].dtype
    for t in tensors[1:]:
        dtype = torch.promote_types(dtype, t.dtype)
    return dtype


def _dot(u: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    # einsum lowers to a batched matmul: ~3x faster than (u * v).sum(-1) over a size-3 dim
    return torch.einsum("...i,...i->...", u, v)


def _safe_norm(v: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(|v|, |v|^2 > tiny)`` with a zero (not NaN) gradient where ``v == 0``."""
    sq = _dot(v, v)
    ok = sq > _TINY_SQ
    return torch.where(ok, torch.sqrt(torch.where(ok, sq, 1.0)), 0.0), ok


def _any_perpendicular(v: torch.Tensor) -> torch.Tensor:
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
    n, ok = _safe_norm(w)
    return torch.where(ok.unsqueeze(-1), w / torch.where(ok, n, 1.0).unsqueeze(-1), ez)


def _normalize(v: torch.Tensor, fallback: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(v / |v|, |v|)``; ``fallback`` (a unit vector) where ``v`` is (nearly) zero."""
    n, ok = _safe_norm(v)
    unit = v / torch.where(ok, n, 1.0).unsqueeze(-1)
    return torch.where(ok.unsqueeze(-1), unit, fallback), n


def _expand(t: torch.Tensor, batch: torch.Size, tail: tuple[int, ...] = ()) -> torch.Tensor:
    return t.to(_WORK).expand(tuple(batch) + tail)


def _closest_point_segment(p: torch.Tensor, a: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
    """Parameter ``t in [0, 1]`` of the point of ``a + t d`` closest to ``p``.

    ``t = clamp((p - a) . d / (d . d), 0, 1)``; ``t = 0`` for a zero-length segment.
    """
    dd = _dot(d, d)
    ok = dd > _TINY_SQ
    t = _dot(p - a, d) / torch.where(ok, dd, 1.0)
    return torch.where(ok, t.clamp(0.0, 1.0), 0.0)


def _closest_segment_segment(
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
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    b = _dot(d1, d2)
    c = _dot(d1, r)
    f = _dot(d2, r)
    deg1 = a <= _TINY_SQ
    deg2 = e <= _TINY_SQ
    a_s = torch.where(deg1, 1.0, a)
    e_s = torch.where(deg2, 1.0, e)
    denom = a * e - b * b
    nonpar = denom > _PARALLEL_SIN2 * a_s * e_s
    s = torch.where(nonpar, ((b * f - c * e) / torch.where(nonpar, denom, 1.0)).clamp(0, 1), 0.0)
    t = (b * s + f) / e_s
    s_t0 = (-c / a_s).clamp(0.0, 1.0)
    s_t1 = ((b - c) / a_s).clamp(0.0, 1.0)
    s = torch.where(t < 0, s_t0, torch.where(t > 1, s_t1, s))
    t = t.clamp(0.0, 1.0)
    # degenerate segments
    s = torch.where(deg2, s_t0, s)
    t = torch.where(deg2, 0.0, t)
    t = torch.where(deg1, torch.where(deg2, 0.0, (f / e_s).clamp(0.0, 1.0)), t)
    s = torch.where(deg1, 0.0, s)
    return s, t


def _segment_box_closest(
    a: torch.Tensor, b: torch.Tensor, h: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Closest points between segment ``a-b`` and the box ``|y_i| <= h_i`` (box frame).

    ``f(t) = sum_i max(|a_i + t d_i| - h_i, 0)^2`` (``d = b - a``) is the squared distance
    from ``p(t)`` to the box; it is convex, C^1 and quadratic between the break points
    ``t = (+-h_i - a_i) / d_i`` (clamped to ``[0, 1]`` and sorted with 0 and 1: 7 pieces).
    On a piece ``[lo, hi]``, ``f = sum_active (c_i + t d_i)^2`` (the axes outside their
    slab at the piece's midpoint, ``c_i = a_i -+ h_i``) is minimal at the stationary point
    ``t = -sum c_i d_i / sum d_i^2`` clamped to ``[lo, hi]`` (``lo`` for a constant piece).
    ``f`` is evaluated at these 7 candidates and the smallest is taken: the exact minimiser.

    Returns ``(s, x, sq)``: the point on the segment, the point of the box
    (``x = clamp(s, -h, h)``) and ``sq = |s - x|^2``.
    """
    d = b - a
    valid = d.abs() > 1e-15
    d_safe = torch.where(valid, d, 1.0)
    t_hi = torch.where(valid, ((h - a) / d_safe).clamp(0.0, 1.0), 0.0)
    t_lo = torch.where(valid, ((-h - a) / d_safe).clamp(0.0, 1.0), 0.0)
    zero = torch.zeros_like(t_hi[..., :1])
    bps = torch.cat([zero, zero + 1.0, t_hi, t_lo], dim=-1).sort(dim=-1).values  # (..., 8)
    lo, hi = bps[..., :-1], bps[..., 1:]  # (..., 7) pieces
    a_, d_, h_ = a.unsqueeze(-2), d.unsqueeze(-2), h.unsqueeze(-2)
    pm = a_ + (0.5 * (lo + hi)).unsqueeze(-1) * d_  # (..., 7, 3) piece midpoints
    up, dn = pm > h_, pm < -h_
    cvec = torch.where(up, a_ - h_, torch.where(dn, a_ + h_, 0.0))
    dvec = torch.where(up | dn, d_, 0.0)
    qa = _dot(dvec, dvec)
    ok = qa > 1e-30
    t_st = -_dot(cvec, dvec) / torch.where(ok, qa, 1.0)
    cand = torch.where(ok, torch.minimum(torch.maximum(t_st, lo), hi), lo)  # (..., 7)
    pc = a_ + cand.unsqueeze(-1) * d_
    ec = pc - torch.minimum(torch.maximum(pc, -h_), h_)
    k = _dot(ec, ec).argmin(dim=-1, keepdim=True)
    t = cand.gather(-1, k)
    s = a + t * d
    x = torch.minimum(torch.maximum(s, -h), h)
    e = s - x
    return s, x, _dot(e, e)


def _segment_box_penetration(a: torch.Tensor, b: torch.Tensor, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Penetration depth of segment ``a-b`` into the box ``|y_i| <= h_i`` (box frame).

    The segment overlaps the box iff the origin lies in the zonotope
    ``P = box (+) (-segment)``, whose facet normals are the box axes ``e_i`` and
    ``d x e_i``. The depth (length of the smallest translation of the segment, along
    ``-u``, that separates it) is ``min_u [max(u.a, u.b) + sum_i h_i |u_i|]`` over these
    12 signed unit directions (exact: distance from an interior point to the boundary
    of a polytope). Returns ``(depth, u)`` with ``u`` the minimising direction.
    """
    d = b - a
    eye = torch.eye(3, dtype=a.dtype, device=a.device).expand(*a.shape[:-1], 3, 3)
    cross = torch.linalg.cross(d.unsqueeze(-2).expand_as(eye), eye)  # d x e_i
    cu, _ = _normalize(cross, eye)
    u = torch.cat([eye, cu], dim=-2)
    u = torch.cat([u, -u], dim=-2)  # (..., 12, 3)
    depth = torch.maximum(_dot(u, a.unsqueeze(-2)), _dot(u, b.unsqueeze(-2)))
    depth = depth + _dot(u.abs(), h.unsqueeze(-2))
    k = depth.argmin(dim=-1, keepdim=True)
    u_min = u.gather(-2, k.unsqueeze(-1).expand(*k.shape, 3)).squeeze(-2)
    return depth.gather(-1, k).squeeze(-1), u_min


def _result(dist, pa, pb, n, dtype) -> DistanceResult:
    return DistanceResult(dist.to(dtype), pa.to(dtype), pb.to(dtype), n.to(dtype))


# --------------------------------------------------------------------------- pairs


def capsule_capsule(c1: Capsule, c2: Capsule) -> DistanceResult:
    """Signed distance between two capsules.

    ``distance = |p - q| - r1 - r2`` with ``p = a1 + s (b1 - a1)``, ``q = a2 + t (b2 - a2)``
    the closest points of the two axis segments (exact closed form, robust for parallel
    and zero-length segments). This is the exact signed distance also for penetration.
    ``normal = (q - p) / |q - p|`` (if the axes intersect: ``d1 x d2`` normalised, or any
    perpendicular of a parallel axis); ``point_a = p + r1 normal``,
    ``point_b = q - r2 normal``.
    """
    dtype = _out_dtype(c1.a, c1.b, c1.radius, c2.a, c2.b, c2.radius)
    batch = _check_broadcast(
        "capsule_capsule",
        c1.a.shape[:-1],
        c1.b.shape[:-1],
        c1.radius.shape,
        c2.a.shape[:-1],
        c2.b.shape[:-1],
        c2.radius.shape,
    )
    a1, b1 = _expand(c1.a, batch, (3,)), _expand(c1.b, batch, (3,))
    a2, b2 = _expand(c2.a, batch, (3,)), _expand(c2.b, batch, (3,))
    r1, r2 = _expand(c1.radius, batch), _expand(c2.radius, batch)
    d1, d2 = b1 - a1, b2 - a2
    s, t = _closest_segment_segment(a1, d1, a2, d2)
    p = a1 + s.unsqueeze(-1) * d1
    q = a2 + t.unsqueeze(-1) * d2
    fallback, _ = _normalize(
        torch.linalg.cross(d1, d2),
        _any_perpendicular(torch.where((_dot(d1, d1) > _TINY_SQ).unsqueeze(-1), d1, d2)),
    )
    n, _ = _normalize(q - p, fallback)
    gap = _dot(q - p, n)  # = |q - p|; gradient = normal (not 0) where the axes intersect
    return _result(gap - r1 - r2, p + r1.unsqueeze(-1) * n, q - r2.unsqueeze(-1) * n, n, dtype)


def capsule_sphere(c: Capsule, s: Sphere) -> DistanceResult:
    """Signed distance between a capsule and a sphere (centre ``m``, radius ``rs``).

    ``p = a + t (b - a)``, ``t = clamp((m - a).(b - a) / |b - a|^2, 0, 1)``;
    ``distance = |m - p| - rc - rs``, ``normal = (m - p) / |m - p|`` (any perpendicular of
    the axis if ``m`` is on it), ``point_a = p + rc normal``, ``point_b = m - rs normal``.
    """
    dtype = _out_dtype(c.a, c.b, c.radius, s.center, s.radius)
    batch = _check_broadcast(
        "capsule_sphere",
        c.a.shape[:-1],
        c.b.shape[:-1],
        c.radius.shape,
        s.center.shape[:-1],
        s.radius.shape,
    )
    a, b = _expand(c.a, batch, (3,)), _expand(c.b, batch, (3,))
    m = _expand(s.center, batch, (3,))
    rc, rs = _expand(c.radius, batch), _expand(s.radius, batch)
    d = b - a
    p = a + _closest_point_segment(m, a, d).unsqueeze(-1) * d
    n, _ = _normalize(m - p, _any_perpendicular(d))
    gap = _dot(m - p, n)  # = |m - p|; gradient = normal (not 0) where m is on the axis
    return _result(gap - rc - rs, p + rc.unsqueeze(-1) * n, m - rs.unsqueeze(-1) * n, n, dtype)


def capsule_halfspace(c: Capsule, h: HalfSpace) -> DistanceResult:
    """Signed distance between a capsule and the half space ``{x : n.x - offset <= 0}``.

    ``distance = min(n.a, n.b) - offset - r`` (exact for both signs); ``normal = -n``;
    ``point_a = e - r n`` with ``e`` the end point attaining the minimum (``a`` on ties),
    ``point_b = point_a + distance * normal`` (its projection onto the boundary plane).
    """
    dtype = _out_dtype(c.a, c.b, c.radius, h.normal, h.offset)
    batch = _check_broadcast(
        "capsule_halfspace",
        c.a.shape[:-1],
        c.b.shape[:-1],
        c.radius.shape,
        h.normal.shape[:-1],
        h.offset.shape,
    )
    a, b = _expand(c.a, batch, (3,)), _expand(c.b, batch, (3,))
    r = _expand(c.radius, batch)
    nrm, off = _expand(h.normal, batch, (3,)), _expand(h.offset, batch)
    ha, hb = _dot(nrm, a) - off, _dot(nrm, b) - off
    pick = (ha <= hb).unsqueeze(-1)
    e = torch.where(pick, a, b)
    dist = torch.minimum(ha, hb) - r
    pa = e - r.unsqueeze(-1) * nrm
    return _result(dist, pa, pa - dist.unsqueeze(-1) * nrm, -nrm, dtype)


def capsule_box(c: Capsule, box: Box) -> DistanceResult:
    """Exact signed distance between a capsule and an oriented box.

    In the box frame (``y = R^T (x - center)``) with the axis segment ``p(t)``:

    * segment outside the box: ``distance = min_t |p(t) - clamp(p(t), -h, h)| - r``,
      minimised exactly over the pieces of the piecewise quadratic squared distance
      (see ``_segment_box_closest``); ``normal`` = unit vector from the segment point
      ``s`` to the box point ``x``; ``point_a = s + r normal``, ``point_b = x``. This
      also covers a capsule penetrating with its axis still outside the box.
    * axis segment intersecting the box: ``distance = -(depth + r)`` with ``depth`` the
      exact translational penetration depth of the segment (``_segment_box_penetration``,
      the minimum over the facet normals of ``box (+) (-segment)``), so ``-distance`` is
      the length of the smallest translation separating capsule and box, as coal's
      GJK/EPA returns. ``normal = u`` is the direction of that translation for the box;
      ``point_a`` is the capsule's deepest point along ``u`` and
      ``point_b = point_a + distance u`` the touching point on the box surface.

    Both branches meet continuously at ``distance = -r`` (axis touching the box).
    """
    dtype = _out_dtype(c.a, c.b, c.radius, box.center, box.rotation, box.half_size)
    batch = _check_broadcast(
        "capsule_box",
        c.a.shape[:-1],
        c.b.shape[:-1],
        c.radius.shape,
        box.center.shape[:-1],
        box.rotation.shape[:-2],
        box.half_size.shape[:-1],
    )
    flat = lambda t, tail=(): _expand(t, batch, tail).reshape(-1, *tail)  # noqa: E731
    a, b, r = flat(c.a, (3,)), flat(c.b, (3,)), flat(c.radius).unsqueeze(-1)
    ctr, rot, h = flat(box.center, (3,)), flat(box.rotation, (3, 3)), flat(box.half_size, (3,))
    # box frame: y = R^T (x - c)
    al = torch.einsum("nji,nj->ni", rot, a - ctr)
    bl = torch.einsum("nji,nj->ni", rot, b - ctr)
    s, x, sq = _segment_box_closest(al, bl, h)
    outside = sq > _TINY_SQ
    n, _ = _normalize(x - s, _any_perpendicular(bl - al))
    dist = _dot(x - s, n)  # = |x - s| where outside
    inside = torch.nonzero(~outside).squeeze(-1)
    if inside.numel():
        # the axis intersects the box (rare in use: handled on that subset only). The
        # witness is the contact of the segment moved out of the box by -depth u.
        ai, bi, hi = al[inside], bl[inside], h[inside]
        depth, u = _segment_box_penetration(ai, bi, hi)
        shift = depth.unsqueeze(-1) * u
        s_in, _, _ = _segment_box_closest(ai - shift, bi - shift, hi)
        dist = dist.index_put((inside,), -depth)
        n = n.index_put((inside,), u)
        s = s.index_put((inside,), s_in + shift)
    dist = dist - r.squeeze(-1)
    pa = s + r * n
    pb = torch.where(outside.unsqueeze(-1), x, pa + dist.unsqueeze(-1) * n)
    pa, pb, n = (torch.einsum("nij,nj->ni", rot, v) for v in (pa, pb, n))
    shape = tuple(batch)
    return _result(
        dist.reshape(shape),
        (pa + ctr).reshape(*shape, 3),
        (pb + ctr).reshape(*shape, 3),
        n.reshape(*shape, 3),
        dtype,
    )
