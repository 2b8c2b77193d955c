"""Fit capsules (or boxes) around the collision geometry of a robot's links (offline).

For each link, the vertices of all its ``<collision>`` elements are loaded: meshes with
trimesh (``process=False``: every vertex of the file is kept), scaled by the mesh ``scale``;
primitives (spheres, cylinders, boxes) as polyhedra that enclose them
(:func:`~geodesic_transfer.collision.link_meshes.primitive_triangles`); all moved into the
link frame by ``T_link_geom``. A link of a robot entry's ``collision_from_visual`` without
collision elements is loaded from its visual elements. Their convex hull is the reference: a
convex shape encloses the geometry iff it encloses the hull's vertices.

A link whose only element is a primitive is taken as it is (:func:`primitive_shape`): a
sphere is a capsule of zero length, a cylinder the capsule on its axis segment with its
radius (the one capsule that contains it and is tangent to its side), a box on a static link
the box itself.

Capsule (segment a-b swept by a ball of radius r), minimum volume
``V = pi r^2 |b - a| + 4/3 pi r^3`` subject to enclosing every vertex:

1. Start from the principal axes (PCA) of the hull vertices through their centroid (each of
   the three axes is tried: for a round link the shortest capsule may not lie along the
   longest axis), plus a few seeded random directions.
2. For an axis line (unit direction u through point c), vertex i has the axial coordinate
   t_i = (p_i - c) . u and the distance rho_i to the line. A radius r >= max rho_i is
   feasible; the segment is then shrunk as far as enclosure allows: vertex i lies in the
   capsule iff t_a - s_i <= t_i <= t_b + s_i with s_i = sqrt(r^2 - rho_i^2) (inside the
   cylinder or one of the end balls), so t_b = max_i (t_i - s_i), t_a = min_i (t_i + s_i)
   (a sphere when t_b <= t_a).
3. Refine the direction (2 parameters), the line position (2) and the radius surplus
   r - max rho (1) with Nelder-Mead on that volume; the enclosure holds by construction
   at every iterate.
4. Final guard: r = max(r, max_i dist(p_i, segment)) + 1e-9 m, so every vertex is inside
   (to rounding) whatever the optimiser returned.

Box: the axis-aligned box in the link frame, or trimesh's minimum-volume oriented bounding
box (``trimesh.bounds.oriented_bounds``) where that is at least 5 % smaller; padded by
1e-9 m.

Compound (several axis-aligned boxes, :func:`fit_split_boxes`): greedy binary splits of the
link's mesh by axis-aligned planes. A part is represented by its mesh EDGES clipped to the
part's side of every plane: a box around the clipped edges encloses the clipped triangles
(a polygon lies in the box of its boundary), so the union of the boxes encloses the whole
surface (and, for a closed mesh, the solid: each part's solid is bounded by its clipped
surface and the planar cut, whose vertices lie on clipped edges). Each step takes the split
(part, axis, one of 48 positions) that lowers the total volume most, while the total drops
to at most ``split_gain`` (default 0.85) times, up to ``max_boxes`` (default 3) boxes. The
candidates of one part and axis are scored from the boxes of its 49 slabs between the
positions: the box of the edges clipped to a run of slabs is the union of the slabs' boxes.
A robot entry's ``fit`` sets both, for the robot or for single links (the Unitree G1's torso:
12 boxes, 0.99, so that its compound follows the chest and the shoulder housings instead of
one box around both).

Choice (:func:`choose_shape`): arm links are always capsules (they move, and the distance
primitives are capsule-vs-X: the robot side of every pair must be a capsule). A link that
is static for both arms (platform, torso, neck, head, clavicles) becomes a box when the box
volume is at most ``box_factor`` (default 0.8, "clearly less") times the capsule volume,
and a compound of boxes when that is at most ``box_factor`` times the better single shape
(ARMAR-6's platform: a wide base with a narrow column up to the torso; one box would fill
the space in front of the robot's hips up to z = 0.77 m).

One concept, the fit of one link's bodies; pairs and renders live beside it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np

from geodesic_transfer.collision.link_meshes import geometry_triangles, link_geometries
from geodesic_transfer.collision.robot_geometry import capsule_volume, segment_distances
from geodesic_transfer.errors import CollisionModelError

ENCLOSURE_PAD = 1e-9  # m added to radii / half sizes after fitting
BOX_FACTOR = 0.8
SPLIT_GAIN = 0.85


@dataclass(frozen=True)
class LinkMesh:
    """All collision-mesh vertices of one link in its link frame, and their convex hull."""

    link: str
    vertices: np.ndarray  # (N, 3) m, link frame, every vertex of every collision mesh
    hull_vertices: np.ndarray  # (H, 3)
    hull_volume: float  # m^3
    mesh_files: tuple[str, ...]  # file names (no directories)
    watertight: tuple[bool, ...]
    edges: np.ndarray | None = None  # (E, 2, 3) unique mesh edges, link frame


@dataclass(frozen=True)
class CapsuleFit:
    a: np.ndarray
    b: np.ndarray
    radius: float

    @property
    def volume(self) -> float:
        return capsule_volume(float(np.linalg.norm(self.b - self.a)), self.radius)


@dataclass(frozen=True)
class BoxFit:
    center: np.ndarray
    rotation: np.ndarray  # columns: box axes in the link frame
    half_size: np.ndarray

    @property
    def volume(self) -> float:
        return float(8.0 * np.prod(self.half_size))


@dataclass(frozen=True)
class LinkFit:
    """The shape chosen for a link and the alternatives' volumes."""

    link: str
    shape: str  # "capsule", "box" or "compound"
    capsule: CapsuleFit
    box: BoxFit | None
    mesh: LinkMesh
    notes: tuple[str, ...] = field(default_factory=tuple)
    compound: tuple[BoxFit, ...] | None = None

    @property
    def volume(self) -> float:
        if self.shape == "compound":
            assert self.compound is not None  # a compound is chosen only where one was fitted
            return float(sum(b.volume for b in self.compound))
        if self.shape == "capsule":
            return self.capsule.volume
        assert self.box is not None  # a box is chosen only where one was fitted
        return self.box.volume

    @property
    def volume_ratio(self) -> float:
        return self.volume / self.mesh.hull_volume


# --------------------------------------------------------------------------- meshes


def load_link_mesh(urdf, link: str, visual: bool = False) -> LinkMesh:
    """Vertices of every collision element of ``link`` (scale and ``T_link_geom`` applied;
    primitives as enclosing polyhedra; ``visual``: the visual elements where the link has no
    collision elements)."""
    import trimesh

    if link not in urdf.links:
        raise CollisionModelError(f"link '{link}' is not in {urdf.source}.")
    parts, files, watertight, edges = [], [], [], []
    for geom in link_geometries(urdf, link, visual):
        if geom.kind == "mesh":
            path = Path(geom.filename)
            if not path.is_file():
                raise CollisionModelError(f"link '{link}': collision mesh '{path}' does not exist.")
        v, faces = geometry_triangles(geom, enclosing=True)
        parts.append(v)
        if len(faces):
            e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), 1)
            e = np.unique(e, axis=0)
            edges.append(v[e])
        if geom.kind == "mesh":
            files.append(Path(geom.filename).name)
            # watertightness needs merged vertices (process=False keeps STL's per-face copies)
            mesh = cast("trimesh.Trimesh", trimesh.load(str(geom.filename), force="mesh", process=False))
            watertight.append(bool(trimesh.Trimesh(mesh.vertices, mesh.faces).is_watertight))
        else:
            files.append(f"<{geom.kind} {' '.join(f'{s:g}' for s in geom.size)}>")
            watertight.append(True)
    if not parts:
        raise CollisionModelError(f"link '{link}' has no collision geometry.")
    vertices = np.concatenate(parts)
    hull = trimesh.convex.convex_hull(vertices)
    return LinkMesh(
        link,
        vertices,
        np.asarray(hull.vertices, dtype=np.float64),
        float(hull.volume),
        tuple(files),
        tuple(watertight),
        np.concatenate(edges) if edges else np.zeros((0, 2, 3)),
    )


# --------------------------------------------------------------------------- capsule


def _perpendicular_basis(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.eye(3)[int(np.argmin(np.abs(u)))]
    e1 = np.cross(u, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


def _capsule_on_line(points: np.ndarray, u: np.ndarray, c: np.ndarray, surplus: float):
    """Minimal capsule with axis on the line (c, u) and radius max rho + surplus."""
    rel = points - c
    t = rel @ u
    rho2 = np.maximum(np.einsum("ij,ij->i", rel, rel) - t * t, 0.0)
    r = math.sqrt(float(rho2.max())) + abs(surplus)
    s = np.sqrt(np.maximum(r * r - rho2, 0.0))
    t_b = float((t - s).max())
    t_a = float((t + s).min())
    if t_b <= t_a:
        t_a = t_b = 0.5 * (t_a + t_b)
    return t_a, t_b, r


def fit_capsule(points: np.ndarray, *, seed: int = 0, restarts: int = 6, polish: int = 3) -> CapsuleFit:
    """Minimum-volume enclosing capsule of ``points`` (N, 3) (see the module docstring)."""
    from scipy.optimize import minimize

    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2:
        raise CollisionModelError(f"fit_capsule needs (N >= 2, 3) points, got {points.shape}.")
    centroid = points.mean(0)
    _, _, vt = np.linalg.svd(points - centroid, full_matrices=False)
    rng = np.random.default_rng(seed)
    starts = [vt[k] for k in range(3)]
    for _ in range(restarts):
        v = rng.normal(size=3)
        starts.append(v / np.linalg.norm(v))
    scale = float(np.linalg.norm(points.max(0) - points.min(0)))

    best = None
    for u0 in starts:
        e1, e2 = _perpendicular_basis(u0)

        def unpack(x, u0=u0, e1=e1, e2=e2):
            u = u0 + x[0] * e1 + x[1] * e2
            u = u / np.linalg.norm(u)
            c = centroid + scale * (x[2] * e1 + x[3] * e2)
            return u, c, scale * x[4]

        def volume(x):
            u, c, surplus = unpack(x)
            t_a, t_b, r = _capsule_on_line(points, u, c, surplus)
            return capsule_volume(t_b - t_a, r)

        x, step = np.zeros(5), 0.05
        for _ in range(polish):  # Nelder-Mead, restarted with a fresh, smaller simplex
            simplex = np.vstack([x] + [x + step * np.eye(5)[k] for k in range(5)])
            res = minimize(
                volume,
                x,
                method="Nelder-Mead",
                options={"initial_simplex": simplex, "xatol": 1e-8, "fatol": 1e-14, "maxiter": 4000, "maxfev": 8000},
            )
            if volume(res.x) <= volume(x):
                x = res.x
            step *= 0.3
        v = volume(x)
        if best is None or v < best[0]:
            best = (v, unpack(x))
    assert best is not None  # starts holds at least the three principal axes
    _, (u, c, surplus) = best
    t_a, t_b, r = _capsule_on_line(points, u, c, surplus)
    a, b = c + t_a * u, c + t_b * u
    r = max(r, float(segment_distances(points, a, b).max())) + ENCLOSURE_PAD
    return CapsuleFit(a, b, r)


# --------------------------------------------------------------------------- box


def fit_box(points: np.ndarray, obb_gain: float = 0.95) -> BoxFit:
    """The link-frame axis-aligned box, or the minimum-volume oriented box where that is at
    least ``1 - obb_gain`` (5 %) smaller."""
    import trimesh

    points = np.asarray(points, dtype=np.float64)
    aabb = _aabb(points)
    to_origin, _ = trimesh.bounds.oriented_bounds(points)
    R = np.linalg.inv(to_origin)[:3, :3]  # box frame -> link frame
    R = R * np.sign(np.linalg.det(R))  # a proper rotation (the box is symmetric)
    local = points @ R  # box-frame coordinates, up to the offset
    lo_l, hi_l = local.min(0), local.max(0)
    obb = BoxFit(R @ (0.5 * (lo_l + hi_l)), R, 0.5 * (hi_l - lo_l) + ENCLOSURE_PAD)
    return obb if obb.volume < obb_gain * aabb.volume else aabb


def _aabb(points: np.ndarray) -> BoxFit:
    lo, hi = points.min(0), points.max(0)
    return BoxFit(0.5 * (lo + hi), np.eye(3), 0.5 * (hi - lo) + ENCLOSURE_PAD)


def _clip_edges(edges: np.ndarray, axis: int, c: float, keep_below: bool) -> np.ndarray:
    """The parts of segments (E, 2, 3) with coordinate ``axis`` <= c (or >= c)."""
    x = edges[:, :, axis] - c
    if not keep_below:
        x = -x
    inside = x <= 0
    both = inside.all(1)
    cross = inside.any(1) & ~both
    kept = [edges[both]]
    if cross.any():
        e = edges[cross].copy()
        xe = x[cross]
        t = xe[:, 0] / (xe[:, 0] - xe[:, 1])
        p = e[:, 0] + t[:, None] * (e[:, 1] - e[:, 0])
        out_end = ~inside[cross]  # the endpoint beyond the plane is replaced by p
        e[out_end[:, 0], 0] = p[out_end[:, 0]]
        e[out_end[:, 1], 1] = p[out_end[:, 1]]
        kept.append(e)
    return np.concatenate(kept)


def _edges_volume(edges: np.ndarray) -> float:
    if len(edges) == 0:
        return 0.0
    pts = edges.reshape(-1, 3)
    return float(np.prod(pts.max(0) - pts.min(0)))


def _slab_bounds(edges: np.ndarray, axis: int, cuts: np.ndarray) -> np.ndarray:
    """(K, 2, 3): the lower and upper corners of the edges clipped to each slab
    cuts[k] <= x <= cuts[k+1] along ``axis`` (+inf / -inf for an empty slab). The box of a run
    of slabs is the union of theirs (an edge restricted to the run is the union of its
    restrictions), so every cut position is scored from these K boxes."""
    out = np.empty((len(cuts) - 1, 2, 3))
    for k in range(len(cuts) - 1):
        pts = _clip_edges(_clip_edges(edges, axis, cuts[k], False), axis, cuts[k + 1], True).reshape(-1, 3)
        out[k] = (pts.min(0), pts.max(0)) if len(pts) else (np.full(3, np.inf), np.full(3, -np.inf))
    return out


def _split_volumes(bounds: np.ndarray) -> np.ndarray:
    """(K - 1,): the two boxes' total volume when the K slabs are cut after slab k (inf where
    one side is empty)."""

    def runs(b):
        lo, hi = np.minimum.accumulate(b[:, 0], 0), np.maximum.accumulate(b[:, 1], 0)
        v = np.prod(np.maximum(hi - lo, 0.0), axis=1)
        return np.where(np.isfinite(lo).all(1), v, np.inf)

    return runs(bounds)[:-1] + runs(bounds[::-1])[::-1][1:]


def fit_split_boxes(
    edges: np.ndarray, max_boxes: int = 3, gain: float = SPLIT_GAIN, positions: int = 48
) -> tuple[BoxFit, ...]:
    """Greedy axis-aligned binary splits of a mesh given by its edges (E, 2, 3) into at most
    ``max_boxes`` boxes, each split lowering the total volume to at most ``gain`` times (see
    the module docstring); one box if no split pays off."""
    edges = np.asarray(edges, dtype=np.float64)
    parts = [edges]
    while len(parts) < max_boxes:
        volumes = [_edges_volume(p) for p in parts]
        total = sum(volumes)
        best = None  # (new total, part, axis, cut)
        for i, part in enumerate(parts):
            pts = part.reshape(-1, 3)
            lo, hi = pts.min(0), pts.max(0)
            for axis in range(3):
                cuts = np.linspace(lo[axis], hi[axis], positions + 2)
                split = _split_volumes(_slab_bounds(part, axis, cuts))
                k = int(np.argmin(split))
                new = total - volumes[i] + float(split[k])
                if np.isfinite(split[k]) and (best is None or new < best[0]):
                    best = (new, i, axis, float(cuts[k + 1]))
        if best is None or best[0] > gain * total:
            break
        _, i, axis, c = best
        parts[i : i + 1] = [_clip_edges(parts[i], axis, c, True), _clip_edges(parts[i], axis, c, False)]
    return tuple(_aabb(p.reshape(-1, 3)) for p in parts)


# --------------------------------------------------------------------------- choice


def choose_shape(
    capsule: CapsuleFit, box: BoxFit | None, box_factor: float = BOX_FACTOR, compound: Sequence[BoxFit] | None = None
) -> str:
    """ "capsule", or "box" / "compound" where clearly (``box_factor``) smaller."""
    shape, volume = "capsule", capsule.volume
    if box is not None and box.volume <= box_factor * volume:
        shape, volume = "box", box.volume
    if compound is not None and len(compound) > 1:
        if sum(b.volume for b in compound) <= box_factor * volume:
            shape = "compound"
    return shape


def primitive_shape(urdf, link: str, static: bool) -> tuple[str, CapsuleFit | BoxFit] | None:
    """A link whose only collision element is a primitive, taken as it is (module docstring):
    ("capsule", fit) for a sphere or a cylinder, ("box", fit) for a box on a static link;
    None otherwise."""
    elements = urdf.links[link].collisions
    if len(elements) != 1 or elements[0].kind == "mesh":
        return None
    geom = elements[0]
    T = np.asarray(geom.T_link_geom, dtype=np.float64)
    R, p = T[:3, :3], T[:3, 3]
    if geom.kind == "sphere":
        return "capsule", CapsuleFit(p.copy(), p.copy(), float(geom.size[0]) + ENCLOSURE_PAD)
    if geom.kind == "cylinder":
        radius, length = float(geom.size[0]), float(geom.size[1])
        half = R @ np.array([0.0, 0.0, 0.5 * length])
        return "capsule", CapsuleFit(p - half, p + half, radius + ENCLOSURE_PAD)
    if geom.kind == "box" and static:
        return "box", BoxFit(p.copy(), R.copy(), 0.5 * np.asarray(geom.size, dtype=np.float64) + ENCLOSURE_PAD)
    return None


def fit_link(
    urdf,
    link: str,
    *,
    static: bool,
    seed: int = 0,
    box_factor: float = BOX_FACTOR,
    max_boxes: int = 3,
    split_gain: float = SPLIT_GAIN,
    visual: bool = False,
) -> LinkFit:
    """Fit one link: a capsule always; when ``static`` (for both arms) also a box and a
    compound of up to ``max_boxes`` boxes; a single primitive is taken as it is
    (:func:`primitive_shape`). ``visual``: fit the visual elements where the link has no
    collision elements."""
    mesh = load_link_mesh(urdf, link, visual)
    primitive = primitive_shape(urdf, link, static)
    if primitive is not None:
        kind, fit = primitive
        note = (f"{urdf.links[link].collisions[0].kind} taken as it is",)
        if kind == "box":
            assert isinstance(fit, BoxFit)
            capsule = fit_capsule(mesh.hull_vertices, seed=seed)
            return LinkFit(link, "box", capsule, fit, mesh, note)
        assert isinstance(fit, CapsuleFit)
        return LinkFit(link, "capsule", fit, None, mesh, note)
    capsule = fit_capsule(mesh.hull_vertices, seed=seed)
    box = fit_box(mesh.hull_vertices) if static else None
    compound = None
    if static and max_boxes > 1 and mesh.edges is not None and len(mesh.edges):
        compound = fit_split_boxes(mesh.edges, max_boxes=max_boxes, gain=split_gain)
    notes = []
    if visual and not urdf.links[link].collisions:
        notes.append("no collision geometry in the URDF: fitted to the visual meshes")
    if not all(mesh.watertight):
        notes.append("mesh not watertight (vertices and edges used; the fit is unaffected)")
    shape = choose_shape(capsule, box, box_factor, compound)
    return LinkFit(link, shape, capsule, box, mesh, tuple(notes), compound if shape == "compound" else None)


def fit_links(
    urdf,
    links: Iterable[str],
    static_links: Sequence[str],
    *,
    seed: int = 0,
    box_factor: float = BOX_FACTOR,
    max_boxes: int = 3,
    split_gain: float = SPLIT_GAIN,
    visual_links: Iterable[str] = (),
    link_rules: Mapping[str, tuple[int, float]] | None = None,
) -> dict[str, LinkFit]:
    """Fit every link of ``links``, all with the same ``seed`` (identical meshes, e.g. the
    two arms' links, get identical fits); ``visual_links`` are fitted to their visual
    elements where they have no collision elements; ``link_rules`` gives single links their
    own (max_boxes, split_gain)."""
    static, visual, rules = set(static_links), set(visual_links), dict(link_rules or {})
    out = {}
    for link in links:
        boxes, gain = rules.get(link, (max_boxes, split_gain))
        out[link] = fit_link(
            urdf,
            link,
            static=link in static,
            seed=seed,
            box_factor=box_factor,
            max_boxes=boxes,
            split_gain=gain,
            visual=link in visual,
        )
    return out


def fit_record(fit: LinkFit) -> dict:
    """The JSON-ready record of how a link was fitted (mesh, hull and volume ratios, notes):
    the ``fit`` entry of its body in the model file (the shape itself is the body's
    ``to_json``)."""
    cap, box = fit.capsule, fit.box
    hull = fit.mesh.hull_volume
    record = {
        "mesh_files": list(fit.mesh.mesh_files),
        "mesh_vertices": int(len(fit.mesh.vertices)),
        "hull_vertices": int(len(fit.mesh.hull_vertices)),
        "hull_volume_m3": hull,
        "volume_m3": fit.volume,
        "volume_ratio_vs_hull": fit.volume / hull,
        "capsule_volume_ratio_vs_hull": cap.volume / hull,
        "box_volume_ratio_vs_hull": None if box is None else box.volume / hull,
        "notes": list(fit.notes),
    }
    if fit.compound is not None:
        record["compound_volume_ratio_vs_hull"] = sum(b.volume for b in fit.compound) / hull
    return record
