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

from geodesic_transfer.collision.kernels import (
    TINY_SQ,
    any_perpendicular,
    capsule_capsule_rows,
    capsule_sphere_rows,
    dot,
    normalize,
    segment_box_closest,
    segment_box_penetration_rows,
)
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
        det = dot(r[..., 0], torch.linalg.cross(r[..., 1], r[..., 2]))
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


def _expand(t: torch.Tensor, batch: torch.Size, tail: tuple[int, ...] = ()) -> torch.Tensor:
    return t.to(_WORK).expand(tuple(batch) + tail)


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
    return _result(*capsule_capsule_rows(a1, b1, r1, a2, b2, r2), dtype)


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
    return _result(*capsule_sphere_rows(a, b, rc, m, rs), dtype)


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
    ha, hb = dot(nrm, a) - off, dot(nrm, b) - off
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
      (see ``kernels.segment_box_closest``); ``normal`` = unit vector from the segment point
      ``s`` to the box point ``x``; ``point_a = s + r normal``, ``point_b = x``. This
      also covers a capsule penetrating with its axis still outside the box.
    * axis segment intersecting the box: ``distance = -(depth + r)`` with ``depth`` the
      exact translational penetration depth of the segment (``kernels.segment_box_penetration``,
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
    s, x, sq = segment_box_closest(al, bl, h)
    outside = sq > TINY_SQ
    n, _ = normalize(x - s, any_perpendicular(bl - al))
    dist = dot(x - s, n)  # = |x - s| where outside
    inside = torch.nonzero(~outside).squeeze(-1)
    if inside.numel():
        # the axis intersects the box (rare in use: handled on that subset only). The
        # witness is the contact of the segment moved out of the box by -depth u.
        ai, bi, hi = al[inside], bl[inside], h[inside]
        depth, u = segment_box_penetration_rows(ai, bi, hi)
        shift = depth.unsqueeze(-1) * u
        s_in, _, _ = segment_box_closest(ai - shift, bi - shift, hi)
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
