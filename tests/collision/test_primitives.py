"""Signed distances of geodesic_transfer.collision.primitives against coal 3 (float64).

coal is the reference: ``coal.distance`` with ``enable_signed_distance`` (the default)
returns the signed distance (minus the penetration depth found by EPA when the shapes
overlap), the witness points and the normal, with the same conventions as ours:
``p2 = p1 + distance * normal``. GJK/EPA tolerances are tightened to 1e-12 so that the
reference is accurate far below the 1e-6 m tolerance. coal's Halfspace gives correct
signed distances for separated shapes too, so it is compared with coal directly.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from geodesic_transfer.collision import (
    Box,
    Capsule,
    HalfSpace,
    Sphere,
    capsule_box,
    capsule_capsule,
    capsule_halfspace,
    capsule_sphere,
)
from geodesic_transfer.errors import CollisionModelError

coal = pytest.importorskip("coal")

N_POSES = 1000
TOL = 1e-6  # metres
F64 = torch.float64


# --------------------------------------------------------------------------- helpers


def _random_rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def _tf(rot: np.ndarray, pos: np.ndarray):
    t = coal.Transform3s()
    t.setRotation(np.asarray(rot, dtype=float))
    t.setTranslation(np.asarray(pos, dtype=float))
    return t


def _coal_capsule(a: np.ndarray, b: np.ndarray, r: float):
    """coal.Capsule(radius, full length) lies along its local z axis, centred."""
    d = b - a
    length = float(np.linalg.norm(d))
    z = d / length if length > 0 else np.array([0.0, 0.0, 1.0])
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return coal.Capsule(float(r), length), _tf(np.stack([x, np.cross(z, x), z], 1), (a + b) / 2)


def _coal_request():
    req = coal.DistanceRequest()
    req.gjk_tolerance = 1e-12
    req.epa_tolerance = 1e-12
    req.gjk_max_iterations = 1000
    req.epa_max_iterations = 1000
    return req


def _coal_distances(pairs) -> dict[str, np.ndarray]:
    req = _coal_request()
    out = {"distance": [], "p1": [], "p2": [], "normal": []}
    for o1, t1, o2, t2 in pairs:
        res = coal.DistanceResult()
        coal.distance(o1, t1, o2, t2, req, res)
        out["distance"].append(res.min_distance)
        out["p1"].append(np.array(res.getNearestPoint1()))
        out["p2"].append(np.array(res.getNearestPoint2()))
        out["normal"].append(np.array(res.normal))
    return {k: np.asarray(v) for k, v in out.items()}


def _random_capsules(rng: np.random.Generator, n: int):
    a = rng.uniform(-1.0, 1.0, (n, 3))
    b = rng.uniform(-1.0, 1.0, (n, 3))
    r = rng.uniform(0.02, 0.3, n)
    return a, b, r


def _capsule(a, b, r) -> Capsule:
    return Capsule(torch.as_tensor(a, dtype=F64), torch.as_tensor(b, dtype=F64), torch.as_tensor(r, dtype=F64))


def _err(x: torch.Tensor, ref: np.ndarray) -> np.ndarray:
    x = x.detach().numpy()
    return np.abs(x - ref) if x.ndim == 1 else np.linalg.norm(x - ref, axis=-1)


def _check_invariants(res, tol: float = 1e-9) -> None:
    """point_b = point_a + distance * normal and |normal| = 1, for every sign."""
    pb = res.point_a + res.distance.unsqueeze(-1) * res.normal
    assert (pb - res.point_b).abs().max().item() < tol
    assert (res.normal.norm(dim=-1) - 1).abs().max().item() < tol
    assert torch.isfinite(res.distance).all()


def _report(name: str, **counts) -> None:
    print(f"{name}: " + ", ".join(f"{k}={v}" for k, v in counts.items()))


# --------------------------------------------------------------------------- vs coal


def test_capsule_capsule_matches_coal():
    rng = np.random.default_rng(1)
    a1, b1, r1 = _random_capsules(rng, N_POSES)
    a2, b2, r2 = _random_capsules(rng, N_POSES)
    # 50 exactly parallel pairs (b2 - a2 parallel to b1 - a1), separated and overlapping
    k = slice(0, 50)
    b2[k] = a2[k] + (b1[k] - a1[k]) * rng.uniform(-1.5, 1.5, (50, 1))
    res = capsule_capsule(_capsule(a1, b1, r1), _capsule(a2, b2, r2))
    ref = _coal_distances(
        (*_coal_capsule(a1[i], b1[i], r1[i]), *_coal_capsule(a2[i], b2[i], r2[i])) for i in range(N_POSES)
    )
    d_err = _err(res.distance, ref["distance"])
    assert d_err.max() < TOL, d_err.max()
    _check_invariants(res)

    # closest points are unique for separated, non-parallel axes
    u1 = (b1 - a1) / np.linalg.norm(b1 - a1, axis=1, keepdims=True)
    u2 = (b2 - a2) / np.linalg.norm(b2 - a2, axis=1, keepdims=True)
    sin = np.linalg.norm(np.cross(u1, u2), axis=1)
    penetrating = ref["distance"] < 0
    unique = ~penetrating & (sin > 1e-3)
    assert unique.sum() > 400 and penetrating.sum() > 100
    p_err = np.maximum(_err(res.point_a, ref["p1"]), _err(res.point_b, ref["p2"]))
    assert p_err[unique].max() < TOL, p_err[unique].max()
    # the normal convention (b's direction of separation) is coal's, both signs
    n_ok = sin > 1e-3
    assert _err(res.normal, ref["normal"])[n_ok].max() < TOL
    _report(
        "capsule_capsule",
        poses=N_POSES,
        max_dist_err=d_err.max(),
        max_point_err=p_err[unique].max(),
        penetrating=int(penetrating.sum()),
        skipped_points_parallel=int((~penetrating & ~unique).sum()),
    )


def test_capsule_sphere_matches_coal():
    rng = np.random.default_rng(2)
    a, b, r = _random_capsules(rng, N_POSES)
    m = rng.uniform(-1.0, 1.0, (N_POSES, 3))
    rs = rng.uniform(0.02, 0.4, N_POSES)
    res = capsule_sphere(_capsule(a, b, r), Sphere(torch.tensor(m), torch.tensor(rs)))
    ref = _coal_distances(
        (*_coal_capsule(a[i], b[i], r[i]), coal.Sphere(rs[i]), _tf(np.eye(3), m[i])) for i in range(N_POSES)
    )
    d_err = _err(res.distance, ref["distance"])
    assert d_err.max() < TOL, d_err.max()
    _check_invariants(res)
    separated = ref["distance"] > 0  # closest points unique whenever separated
    assert separated.sum() > 500 and (~separated).sum() > 50
    p_err = np.maximum(_err(res.point_a, ref["p1"]), _err(res.point_b, ref["p2"]))
    assert p_err[separated].max() < TOL, p_err[separated].max()
    assert _err(res.normal, ref["normal"]).max() < TOL
    _report(
        "capsule_sphere",
        poses=N_POSES,
        max_dist_err=d_err.max(),
        max_point_err=p_err[separated].max(),
        penetrating=int((~separated).sum()),
    )


def test_capsule_halfspace_matches_coal():
    rng = np.random.default_rng(3)
    a, b, r = _random_capsules(rng, N_POSES)
    n = rng.normal(size=(N_POSES, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    off = rng.uniform(-1.5, 1.5, N_POSES)
    res = capsule_halfspace(_capsule(a, b, r), HalfSpace(torch.tensor(n), torch.tensor(off)))
    ref = _coal_distances(
        (*_coal_capsule(a[i], b[i], r[i]), coal.Halfspace(n[i], off[i]), _tf(np.eye(3), 0 * n[i]))
        for i in range(N_POSES)
    )
    d_err = _err(res.distance, ref["distance"])
    assert d_err.max() < TOL, d_err.max()
    _check_invariants(res)
    # closed form as a second reference
    closed = np.minimum((n * a).sum(1), (n * b).sum(1)) - off - r
    assert np.abs(res.distance.numpy() - closed).max() < 1e-12
    # points are unique unless the axis is parallel to the plane; coal's penetrating
    # witness is also the deepest end point, so penetration is compared as well
    u = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    unique = np.abs((u * n).sum(1)) > 1e-3
    penetrating = ref["distance"] < 0
    assert (unique & ~penetrating).sum() > 300 and penetrating.sum() > 300
    p_err = np.maximum(_err(res.point_a, ref["p1"]), _err(res.point_b, ref["p2"]))
    assert p_err[unique].max() < TOL, p_err[unique].max()
    assert _err(res.normal, ref["normal"]).max() < TOL
    _report(
        "capsule_halfspace",
        poses=N_POSES,
        max_dist_err=d_err.max(),
        max_point_err=p_err[unique].max(),
        penetrating=int(penetrating.sum()),
        skipped_points_parallel=int((~unique).sum()),
    )


def _random_boxes(rng: np.random.Generator, n: int):
    return (
        rng.uniform(-0.7, 0.7, (n, 3)),
        _random_rotations(rng, n),
        rng.uniform(0.05, 0.6, (n, 3)),
    )


def test_capsule_box_matches_coal():
    rng = np.random.default_rng(4)
    a, b, r = _random_capsules(rng, N_POSES)
    c, rot, h = _random_boxes(rng, N_POSES)
    # 50 poses with an axis-aligned box and axis-parallel segments (degenerate pieces)
    k = slice(0, 50)
    rot[k] = np.eye(3)
    b[k] = a[k]
    b[k, 0] += rng.uniform(0.1, 1.0, 50)
    box = Box(torch.tensor(c), torch.tensor(rot), torch.tensor(h))
    res = capsule_box(_capsule(a, b, r), box)
    ref = _coal_distances(
        (*_coal_capsule(a[i], b[i], r[i]), coal.Box(*(2 * h[i])), _tf(rot[i], c[i])) for i in range(N_POSES)
    )
    d_err = _err(res.distance, ref["distance"])
    penetrating = ref["distance"] < 0
    # axis segment inside the box (the penetration-depth branch), by dense sampling
    al = np.einsum("nji,nj->ni", rot, a - c)
    bl = np.einsum("nji,nj->ni", rot, b - c)
    t = np.linspace(0.0, 1.0, 2001)
    p = al[:, None] + t[None, :, None] * (bl - al)[:, None]
    axis_inside = (np.abs(p) <= h[:, None]).all(-1).any(-1)
    assert d_err.max() < TOL, d_err.max()
    assert penetrating.sum() > 200 and axis_inside.sum() > 100
    _check_invariants(res)

    # point_b on the box surface, point_a on the capsule surface, for every pose
    pbl = np.einsum("nji,nj->ni", rot, res.point_b.numpy() - c)
    assert np.abs(np.max(np.abs(pbl) - h, axis=1)).max() < 1e-9
    pa = res.point_a.numpy()
    s = np.clip(np.einsum("ni,ni->n", pa - a, b - a) / np.einsum("ni,ni->n", b - a, b - a), 0, 1)
    assert np.abs(np.linalg.norm(pa - a - s[:, None] * (b - a), axis=1) - r).max() < 1e-9

    # closest points are unique for separated shapes unless the axis is parallel to a face
    u = (bl - al) / np.linalg.norm(bl - al, axis=1, keepdims=True)
    unique = ~penetrating & (np.abs(u).min(axis=1) > 1e-3)
    assert unique.sum() > 500
    p_err = np.maximum(_err(res.point_a, ref["p1"]), _err(res.point_b, ref["p2"]))
    assert p_err[unique].max() < TOL, p_err[unique].max()
    assert _err(res.normal, ref["normal"])[~penetrating].max() < TOL
    _report(
        "capsule_box",
        poses=N_POSES,
        max_dist_err=d_err.max(),
        max_dist_err_penetrating=d_err[penetrating].max(),
        max_point_err=p_err[unique].max(),
        penetrating=int(penetrating.sum()),
        axis_inside_box=int(axis_inside.sum()),
        skipped_points=int((~unique).sum()),
    )


def test_capsule_box_penetration_is_minimal_separating_translation():
    """Moving the box by -distance along normal just separates it (distance -> 0)."""
    rng = np.random.default_rng(5)
    a, b, r = _random_capsules(rng, 400)
    c, rot, h = _random_boxes(rng, 400)
    cap = _capsule(a, b, r)
    res = capsule_box(cap, Box(torch.tensor(c), torch.tensor(rot), torch.tensor(h)))
    pen = res.distance < 0
    assert pen.sum() > 50
    moved = torch.tensor(c) - res.distance.unsqueeze(-1) * res.normal
    after = capsule_box(cap, Box(moved, torch.tensor(rot), torch.tensor(h))).distance
    assert after[pen].abs().max().item() < 1e-9


def test_degenerate_capsules_match_coal():
    """Zero-length capsules (spheres), touching and coincident shapes."""
    rng = np.random.default_rng(6)
    n = 100
    a = rng.uniform(-1, 1, (n, 3))
    r = rng.uniform(0.05, 0.3, n)
    cap = _capsule(a, a, r)  # a == b
    m = rng.uniform(-1, 1, (n, 3))
    rs = rng.uniform(0.05, 0.3, n)
    res = capsule_sphere(cap, Sphere(torch.tensor(m), torch.tensor(rs)))
    ref = _coal_distances(
        (coal.Sphere(r[i]), _tf(np.eye(3), a[i]), coal.Sphere(rs[i]), _tf(np.eye(3), m[i])) for i in range(n)
    )
    assert _err(res.distance, ref["distance"]).max() < TOL
    c, rot, h = _random_boxes(rng, n)
    res = capsule_box(cap, Box(torch.tensor(c), torch.tensor(rot), torch.tensor(h)))
    ref = _coal_distances(
        (coal.Sphere(r[i]), _tf(np.eye(3), a[i]), coal.Box(*(2 * h[i])), _tf(rot[i], c[i])) for i in range(n)
    )
    assert _err(res.distance, ref["distance"]).max() < TOL
    _check_invariants(res)
    # a zero-length capsule against a capsule, either way round (coal: sphere vs capsule)
    a2, b2, r2 = _random_capsules(rng, n)
    ref = _coal_distances(
        (coal.Sphere(r[i]), _tf(np.eye(3), a[i]), *_coal_capsule(a2[i], b2[i], r2[i])) for i in range(n)
    )
    for first, second in ((cap, _capsule(a2, b2, r2)), (_capsule(a2, b2, r2), cap)):
        res = capsule_capsule(first, second)
        assert _err(res.distance, ref["distance"]).max() < TOL
        _check_invariants(res)
    # coincident / intersecting axes: finite values, finite gradients
    pa = torch.tensor([[0.0, 0, 0], [-1, 0, 0], [0, 0, 0]], dtype=F64, requires_grad=True)
    pb = torch.tensor([[1.0, 0, 0], [1, 0, 0], [0, 0, 0]], dtype=F64)
    qa = torch.tensor([[0.5, -1, 0], [-1, 0, 0], [0, 0, 0]], dtype=F64)
    qb = torch.tensor([[0.5, 1, 0], [1, 0, 0], [0, 0, 0]], dtype=F64)
    out = capsule_capsule(Capsule(pa, pb, 0.1), Capsule(qa, qb, 0.2))
    assert torch.allclose(out.distance, torch.full((3,), -0.3, dtype=F64))
    _check_invariants(out)
    out.distance.sum().backward()
    assert torch.isfinite(pa.grad).all()
    assert torch.allclose(out.normal[0], torch.tensor([0.0, 0, 1], dtype=F64))  # d1 x d2
    box = Box(torch.zeros(3, dtype=F64), torch.eye(3, dtype=F64), torch.ones(3, dtype=F64))
    touching = capsule_box(
        Capsule(torch.tensor([1.5, 0, 0], dtype=F64), torch.tensor([1.5, 0, 1], dtype=F64), 0.5),
        box,
    )
    assert abs(touching.distance.item()) < 1e-15


# --------------------------------------------------------------------------- gradients


def _rotation(w: torch.Tensor) -> torch.Tensor:
    """exp of the skew matrix of w (a differentiable rotation parameterisation)."""
    z = torch.zeros_like(w[..., 0])
    k = torch.stack(
        [
            torch.stack([z, -w[..., 2], w[..., 1]], -1),
            torch.stack([w[..., 2], z, -w[..., 0]], -1),
            torch.stack([-w[..., 1], w[..., 0], z], -1),
        ],
        -2,
    )
    return torch.linalg.matrix_exp(k)


def _grad_capsule(gen: torch.Generator, n: int):
    a = torch.rand(n, 3, generator=gen, dtype=F64) * 2 - 1
    b = torch.rand(n, 3, generator=gen, dtype=F64) * 2 - 1
    r = torch.rand(n, generator=gen, dtype=F64) * 0.2 + 0.05
    return [t.requires_grad_() for t in (a, b, r)]


def test_gradcheck_capsule_capsule():
    gen = torch.Generator().manual_seed(10)
    args = _grad_capsule(gen, 12) + _grad_capsule(gen, 12)

    def f(a, b, r, a2, b2, r2):
        return capsule_capsule(Capsule(a, b, r), Capsule(a2, b2, r2)).distance

    assert (f(*args) < 0).any() and (f(*args) > 0).any()
    assert torch.autograd.gradcheck(f, args)


def test_gradcheck_capsule_sphere():
    gen = torch.Generator().manual_seed(11)
    m = (torch.rand(12, 3, generator=gen, dtype=F64) * 2 - 1).requires_grad_()
    rs = (torch.rand(12, generator=gen, dtype=F64) * 0.3 + 0.05).requires_grad_()
    args = _grad_capsule(gen, 12) + [m, rs]

    def f(a, b, r, m, rs):
        return capsule_sphere(Capsule(a, b, r), Sphere(m, rs)).distance

    assert (f(*args) < 0).any() and (f(*args) > 0).any()
    assert torch.autograd.gradcheck(f, args)


def test_gradcheck_capsule_halfspace():
    gen = torch.Generator().manual_seed(12)
    v = torch.randn(12, 3, generator=gen, dtype=F64)
    caps = _grad_capsule(gen, 12)
    # place the planes so that 6 capsules are separated and 6 penetrate (by 0.05..0.3 m)
    n = v / v.norm(dim=-1, keepdim=True)
    low = torch.minimum((n * caps[0]).sum(-1), (n * caps[1]).sum(-1)) - caps[2]
    sign = torch.tensor([1.0, -1.0], dtype=F64).repeat_interleave(6)
    gap = torch.linspace(0.05, 0.3, 6, dtype=F64).repeat(2) * sign
    off = (low - gap).detach()
    args = caps + [v.requires_grad_(), off.requires_grad_()]

    def f(a, b, r, v, off):
        plane = HalfSpace(v / v.norm(dim=-1, keepdim=True), off)
        return capsule_halfspace(Capsule(a, b, r), plane).distance

    assert (f(*args) < 0).any() and (f(*args) > 0).any()
    assert torch.autograd.gradcheck(f, args)


def test_gradcheck_capsule_box():
    """Covers all three regimes: separated, penetrating with the axis outside the box,
    and the axis inside the box (penetration-depth branch, face and edge directions)."""
    gen = torch.Generator().manual_seed(13)
    n = 24
    c = (torch.rand(n, 3, generator=gen, dtype=F64) * 1.4 - 0.7).requires_grad_()
    w = torch.randn(n, 3, generator=gen, dtype=F64).requires_grad_()
    h = (torch.rand(n, 3, generator=gen, dtype=F64) * 0.5 + 0.1).requires_grad_()
    caps = _grad_capsule(gen, n)
    with torch.no_grad():
        # axis through the box, off-centre (a centred axis is a kink: u and -u tie)
        noise = 0.05 * torch.randn(8, 3, generator=gen, dtype=F64)
        c[:8] = 0.5 * (caps[0][:8] + caps[1][:8]) + noise
    args = caps + [c, w, h]

    def f(a, b, r, c, w, h):
        return capsule_box(Capsule(a, b, r), Box(c, _rotation(w), h)).distance

    with torch.no_grad():  # make 4 separated axes penetrate with their capsule only
        seg = f(*args) + caps[2]
        sep = torch.nonzero(seg > 0.1).squeeze(-1)[:4]
        caps[2][sep] = seg[sep] + 0.05
    d = f(*args)
    seg = d + args[2]  # distance of the axis segment
    assert (d > 0).sum() > 3 and ((d < 0) & (seg > 0)).sum() > 0 and (seg < 0).sum() > 3
    assert torch.autograd.gradcheck(f, args)


def test_normal_is_gradient_of_distance_wrt_translation():
    """d distance / d(translation of b) = normal and d / d(translation of a) = -normal,
    for separated and penetrating poses alike (the documented sign convention)."""
    rng = np.random.default_rng(9)
    n = 200
    a, b, r = _random_capsules(rng, n)
    c, rot, h = _random_boxes(rng, n)
    nh = rng.normal(size=(n, 3))
    nh /= np.linalg.norm(nh, axis=1, keepdims=True)
    t = torch.tensor
    shapes_b = {
        capsule_box: lambda da: Box(t(c) + da, t(rot), t(h)),
        capsule_sphere: lambda da: Sphere(t(c) + da, t(h[:, 0])),
        capsule_capsule: lambda da: Capsule(t(c) + da, t(c + h) + da, 0.1),
        capsule_halfspace: lambda da: HalfSpace(t(nh), t(c[:, 0]) + (t(nh) * da).sum(-1)),
    }
    for fn, make_b in shapes_b.items():
        da = torch.zeros(n, 3, dtype=F64, requires_grad=True)
        db = torch.zeros(n, 3, dtype=F64, requires_grad=True)
        res = fn(Capsule(t(a) + da, t(b) + da, t(r)), make_b(db))
        g_a, g_b = torch.autograd.grad(res.distance.sum(), (da, db))
        assert (res.distance < 0).sum() > 10 and (res.distance > 0).sum() > 10, fn.__name__
        assert (g_b - res.normal).abs().max() < 1e-9, fn.__name__
        assert (g_a + res.normal).abs().max() < 1e-9, fn.__name__


# --------------------------------------------------------------------------- batching, dtype


def test_batch_equals_loop_and_broadcasts():
    rng = np.random.default_rng(7)
    a, b, r = _random_capsules(rng, 20)
    c, rot, h = _random_boxes(rng, 8)
    caps = Capsule(torch.tensor(a).view(20, 1, 3), torch.tensor(b).view(20, 1, 3), torch.tensor(r).view(20, 1))
    boxes = Box(
        torch.tensor(c).view(1, 8, 3),
        torch.tensor(rot).view(1, 8, 3, 3),
        torch.tensor(h).view(1, 8, 3),
    )
    spheres = Sphere(torch.tensor(c).view(1, 8, 3), torch.tensor(h[:, 0]).view(1, 8))
    n = rng.normal(size=(8, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    halfspaces = HalfSpace(torch.tensor(n).view(1, 8, 3), torch.tensor(c[:, 0]).view(1, 8))
    other_caps = Capsule(torch.tensor(c).view(1, 8, 3), torch.tensor(c + h).view(1, 8, 3), 0.1)
    t = torch.tensor
    cases = [
        (capsule_box, boxes, lambda j: Box(t(c[j]), t(rot[j]), t(h[j]))),
        (capsule_sphere, spheres, lambda j: Sphere(t(c[j]), t(h[j, 0]))),
        (capsule_halfspace, halfspaces, lambda j: HalfSpace(t(n[j]), t(c[j, 0]))),
        (capsule_capsule, other_caps, lambda j: Capsule(t(c[j]), t(c[j] + h[j]), 0.1)),
    ]
    for fn, batched, single in cases:
        res = fn(caps, batched)
        assert res.distance.shape == (20, 8) and res.point_a.shape == (20, 8, 3)
        for i in range(20):
            cap_i = Capsule(torch.tensor(a[i]), torch.tensor(b[i]), torch.tensor(r[i]))
            for j in range(8):
                one = fn(cap_i, single(j))
                assert one.distance.shape == ()
                for field in ("distance", "point_a", "point_b", "normal"):
                    assert torch.allclose(getattr(res, field)[i, j], getattr(one, field), atol=1e-12, rtol=0), (
                        fn.__name__,
                        field,
                    )


def test_float32_preserved():
    rng = np.random.default_rng(8)
    a, b, r = _random_capsules(rng, 64)
    c, rot, h = _random_boxes(rng, 64)
    f32 = lambda x: torch.tensor(x, dtype=torch.float32)  # noqa: E731
    res32 = capsule_box(Capsule(f32(a), f32(b), f32(r)), Box(f32(c), f32(rot), f32(h)))
    res64 = capsule_box(
        _capsule(f32(a).double(), f32(b).double(), f32(r).double()),
        Box(f32(c).double(), f32(rot).double(), f32(h).double()),
    )
    for field in ("distance", "point_a", "point_b", "normal"):
        assert getattr(res32, field).dtype == torch.float32
        assert torch.allclose(getattr(res32, field).double(), getattr(res64, field), atol=1e-6)
    cap32 = Capsule(f32(a), f32(b), f32(r))
    assert capsule_capsule(cap32, cap32).distance.dtype == torch.float32
    assert capsule_sphere(cap32, Sphere(f32(c), f32(r))).point_a.dtype == torch.float32
    hs = HalfSpace(f32([0.0, 0.0, 1.0]), f32(0.0))
    assert capsule_halfspace(cap32, hs).normal.dtype == torch.float32


# --------------------------------------------------------------------------- bad input


def test_invalid_input_raises_collision_model_error():
    z3 = torch.zeros(3, dtype=F64)
    err = CollisionModelError
    with pytest.raises(err, match=r"Capsule\.radius must be > 0 m.*got a minimum of 0 m"):
        Capsule(z3, z3 + 1, torch.tensor([0.1, 0.0], dtype=F64))
    with pytest.raises(CollisionModelError, match=r"Capsule\.radius must be > 0 m.*-0\.1"):
        Capsule(z3, z3 + 1, -0.1)
    with pytest.raises(CollisionModelError, match=r"Sphere\.radius must be > 0 m"):
        Sphere(z3, 0.0)
    with pytest.raises(CollisionModelError, match=r"Box\.half_size must be > 0 m.*Pass a positive"):
        Box(z3, torch.eye(3, dtype=F64), torch.tensor([0.1, 0.0, 0.2], dtype=F64))
    with pytest.raises(err, match=r"Capsule\.a must have shape \(\.\.\., 3\).*\(4, 2\)"):
        Capsule(torch.zeros(4, 2), torch.zeros(4, 3), 0.1)
    with pytest.raises(err, match=r"Box\.rotation must have shape \(\.\.\., 3, 3\)"):
        Box(z3, torch.eye(4, dtype=F64), z3 + 1)
    with pytest.raises(CollisionModelError, match=r"Box\.rotation must be a proper rotation"):
        Box(z3, -torch.eye(3, dtype=F64), z3 + 1)
    with pytest.raises(CollisionModelError, match=r"HalfSpace\.normal must be a unit vector"):
        HalfSpace(torch.tensor([0.0, 0.0, 2.0], dtype=F64), 0.0)
    with pytest.raises(CollisionModelError, match=r"NaN or inf"):
        Sphere(torch.tensor([0.0, float("nan"), 0.0]), 0.1)
    caps = Capsule(torch.zeros(4, 3, dtype=F64), torch.ones(4, 3, dtype=F64), 0.1)
    spheres = Sphere(torch.zeros(5, 3, dtype=F64), 0.1)
    with pytest.raises(err, match=r"capsule_sphere: batch shapes .* do not broadcast"):
        capsule_sphere(caps, spheres)
