"""Fit capsules (or boxes) around the collision meshes of a robot's links.

For each link, the vertices of all its ``<collision>`` meshes are loaded with trimesh
(``process=False``: every vertex of the file is kept), scaled by the mesh ``scale`` and
moved into the link frame by ``T_link_geom``. Their convex hull is the reference: a convex
shape encloses the mesh iff it encloses the hull's vertices.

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

Box: the smaller of the axis-aligned box in the link frame and trimesh's minimum-volume
oriented bounding box (``trimesh.bounds.oriented_bounds``), padded by 1e-9 m.

Choice (:func:`choose_shape`): arm links are always capsules (they move, and the distance
primitives are capsule-vs-X: the robot side of every pair must be a capsule). A link that
is static for both arms (platform, torso, neck, head, clavicles) becomes a box when the box
volume is at most ``box_factor`` (default 0.8, "clearly less") times the capsule volume.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from geodesic_transfer.errors import CollisionModelError

ENCLOSURE_PAD = 1e-9  # m added to radii / half sizes after fitting
BOX_FACTOR = 0.8


@dataclass(frozen=True)
class LinkMesh:
    """All collision-mesh vertices of one link in its link frame, and their convex hull."""

    link: str
    vertices: np.ndarray  # (N, 3) m, link frame, every vertex of every collision mesh
    hull_vertices: np.ndarray  # (H, 3)
    hull_volume: float  # m^3
    mesh_files: tuple[str, ...]  # file names (no directories)
    watertight: tuple[bool, ...]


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
    shape: str  # "capsule" or "box"
    capsule: CapsuleFit
    box: BoxFit | None
    mesh: LinkMesh
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def volume(self) -> float:
        return self.capsule.volume if self.shape == "capsule" else self.box.volume

    @property
    def volume_ratio(self) -> float:
        return self.volume / self.mesh.hull_volume


def capsule_volume(length: float, radius: float) -> float:
    return math.pi * radius**2 * length + 4.0 / 3.0 * math.pi * radius**3


# --------------------------------------------------------------------------- meshes


def load_link_mesh(urdf, link: str) -> LinkMesh:
    """Vertices of every collision mesh of ``link`` (scale and ``T_link_geom`` applied)."""
    import trimesh

    if link not in urdf.links:
        raise CollisionModelError(f"link '{link}' is not in {urdf.source}.")
    parts, files, watertight = [], [], []
    for geom in urdf.links[link].collisions:
        if geom.kind != "mesh":
            raise CollisionModelError(
                f"link '{link}': collision geometry of kind '{geom.kind}' is not supported by "
                "the fitter (only meshes)."
            )
        path = Path(geom.filename)
        if not path.is_file():
            raise CollisionModelError(f"link '{link}': collision mesh '{path}' does not exist.")
        mesh = trimesh.load(str(path), force="mesh", process=False)
        v = np.asarray(mesh.vertices, dtype=np.float64) * np.asarray(geom.scale, dtype=np.float64)
        T = np.asarray(geom.T_link_geom, dtype=np.float64)
        parts.append(v @ T[:3, :3].T + T[:3, 3])
        files.append(path.name)
        watertight.append(bool(mesh.is_watertight))
    if not parts:
        raise CollisionModelError(f"link '{link}' has no collision geometry.")
    vertices = np.concatenate(parts)
    hull = trimesh.convex.convex_hull(vertices)
    return LinkMesh(
        link, vertices, np.asarray(hull.vertices, dtype=np.float64), float(hull.volume),
        tuple(files), tuple(watertight),
    )


def link_mesh_triangles(urdf, link: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(vertices (N, 3) in the link frame, faces (F, 3)) of each collision mesh of ``link``."""
    import trimesh

    out = []
    for geom in urdf.links[link].collisions:
        if geom.kind != "mesh":
            continue
        mesh = trimesh.load(str(geom.filename), force="mesh", process=False)
        v = np.asarray(mesh.vertices, dtype=np.float64) * np.asarray(geom.scale, dtype=np.float64)
        T = np.asarray(geom.T_link_geom, dtype=np.float64)
        out.append((v @ T[:3, :3].T + T[:3, 3], np.asarray(mesh.faces, dtype=np.int64)))
    return out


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


def _segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = b - a
    dd = float(d @ d)
    t = np.zeros(len(points)) if dd < 1e-24 else np.clip((points - a) @ d / dd, 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * d), axis=1)


def fit_capsule(points: np.ndarray, *, seed: int = 0, restarts: int = 6,
                polish: int = 3) -> CapsuleFit:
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
                volume, x, method="Nelder-Mead",
                options={"initial_simplex": simplex, "xatol": 1e-8, "fatol": 1e-14,
                         "maxiter": 4000, "maxfev": 8000},
            )
            if volume(res.x) <= volume(x):
                x = res.x
            step *= 0.3
        v = volume(x)
        if best is None or v < best[0]:
            best = (v, unpack(x))
    _, (u, c, surplus) = best
    t_a, t_b, r = _capsule_on_line(points, u, c, surplus)
    a, b = c + t_a * u, c + t_b * u
    r = max(r, float(_segment_distances(points, a, b).max())) + ENCLOSURE_PAD
    return CapsuleFit(a, b, r)


# --------------------------------------------------------------------------- box


def fit_box(points: np.ndarray) -> BoxFit:
    """The smaller of the link-frame axis-aligned box and the minimum-volume oriented box."""
    import trimesh

    points = np.asarray(points, dtype=np.float64)
    lo, hi = points.min(0), points.max(0)
    aabb = BoxFit(0.5 * (lo + hi), np.eye(3), 0.5 * (hi - lo) + ENCLOSURE_PAD)
    to_origin, _ = trimesh.bounds.oriented_bounds(points)
    R = np.linalg.inv(to_origin)[:3, :3]  # box frame -> link frame
    R = R * np.sign(np.linalg.det(R))  # a proper rotation (the box is symmetric)
    local = points @ R  # box-frame coordinates, up to the offset
    lo_l, hi_l = local.min(0), local.max(0)
    obb = BoxFit(R @ (0.5 * (lo_l + hi_l)), R, 0.5 * (hi_l - lo_l) + ENCLOSURE_PAD)
    return obb if obb.volume < aabb.volume * (1 - 1e-9) else aabb


def box_contains(box: BoxFit, points: np.ndarray) -> np.ndarray:
    """Per point: how far outside the box it lies (<= 0 inside), m."""
    local = (np.asarray(points) - box.center) @ box.rotation
    return (np.abs(local) - box.half_size).max(axis=1)


# --------------------------------------------------------------------------- choice


def choose_shape(capsule: CapsuleFit, box: BoxFit | None, box_factor: float = BOX_FACTOR) -> str:
    if box is not None and box.volume <= box_factor * capsule.volume:
        return "box"
    return "capsule"


def fit_link(urdf, link: str, *, static: bool, seed: int = 0,
             box_factor: float = BOX_FACTOR) -> LinkFit:
    """Fit one link: a capsule always, a box too when ``static`` (for both arms)."""
    mesh = load_link_mesh(urdf, link)
    capsule = fit_capsule(mesh.hull_vertices, seed=seed)
    box = fit_box(mesh.hull_vertices) if static else None
    notes = []
    if not all(mesh.watertight):
        notes.append("mesh not watertight (vertices and hull used; the fit is unaffected)")
    return LinkFit(link, choose_shape(capsule, box, box_factor), capsule, box, mesh, tuple(notes))


def fit_links(urdf, links: Iterable[str], static_links: Sequence[str], *, seed: int = 0,
              box_factor: float = BOX_FACTOR) -> dict[str, LinkFit]:
    """Fit every link of ``links``, all with the same ``seed`` (identical meshes, e.g. the
    two arms' links, get identical fits)."""
    static = set(static_links)
    return {
        link: fit_link(urdf, link, static=link in static, seed=seed, box_factor=box_factor)
        for link in links
    }


def fit_to_body(fit: LinkFit) -> dict:
    """JSON-ready description of a fitted link (see robot_geometry for the format)."""
    cap, box = fit.capsule, fit.box
    body: dict = {"type": fit.shape}
    if fit.shape == "capsule":
        body.update(a=cap.a.tolist(), b=cap.b.tolist(), radius=cap.radius)
    else:
        body.update(center=box.center.tolist(), rotation=box.rotation.tolist(),
                    half_size=box.half_size.tolist())
    body["fit"] = {
        "mesh_files": list(fit.mesh.mesh_files),
        "mesh_vertices": int(len(fit.mesh.vertices)),
        "hull_vertices": int(len(fit.mesh.hull_vertices)),
        "hull_volume_m3": fit.mesh.hull_volume,
        "volume_m3": fit.volume,
        "volume_ratio_vs_hull": fit.volume_ratio,
        "capsule_volume_ratio_vs_hull": cap.volume / fit.mesh.hull_volume,
        "box_volume_ratio_vs_hull": None if box is None else box.volume / fit.mesh.hull_volume,
        "notes": list(fit.notes),
    }
    return body


# --------------------------------------------------------------------------- whole robot


def build_collision_model(robot: str = "armar6", *, seed: int = 0, samples: int | None = None,
                          margin: float | None = None, box_factor: float = BOX_FACTOR,
                          progress=None):
    """Fit every link with collision meshes, then derive both arms' self-collision pairs.

    Returns a :class:`~geodesic_transfer.collision.robot_geometry.CollisionModel` ready for
    :func:`~geodesic_transfer.collision.robot_geometry.save_collision_model`.
    """
    import importlib.metadata

    from geodesic_transfer.collision import self_collision as sc
    from geodesic_transfer.collision.robot_geometry import (
        BoxShape,
        CapsuleShape,
        CollisionModel,
    )
    from geodesic_transfer.robot.registry import ROBOTS, load_robot

    say = progress or (lambda msg: None)
    spec = ROBOTS[robot]
    arms = {side: load_robot(robot, side) for side in spec.arms}
    urdf = next(iter(arms.values())).urdf
    moving = {n for a in arms.values() for n in a.moving_links()}
    links = [n for n, link in urdf.links.items() if link.collisions]
    skipped = [n for n in urdf.links if n not in links]
    static = [n for n in links if n not in moving]
    say(f"fitting {len(links)} links ({len(static)} static: {', '.join(static)})")
    fits = fit_links(urdf, links, static, seed=seed, box_factor=box_factor)
    bodies = {}
    for name, fit in fits.items():
        body = fit_to_body(fit)
        if fit.shape == "capsule":
            bodies[name] = CapsuleShape(name, fit.capsule.a, fit.capsule.b, fit.capsule.radius,
                                        body["fit"])
        else:
            bodies[name] = BoxShape(name, fit.box.center, fit.box.rotation, fit.box.half_size,
                                    body["fit"])
        say(f"  {name:16s} {fit.shape:8s} volume / hull = {fit.volume_ratio:.3f}")

    def version(dist):
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            return None

    provenance = {
        "generated_by": "scripts/fit_capsules.py (geodesic_transfer.collision.fitting)",
        "armar_version": version("armar") if robot == "armar6" else None,
        "urdf": Path(spec.urdf_path()).name,
        "trimesh_version": version("trimesh"),
        "scipy_version": version("scipy"),
        "fit_seed": seed,
        "capsule_fit": "PCA axes + seeded random starts, Nelder-Mead over axis direction, "
                       "axis offset and radius surplus; segment shrunk to enclosure; radius "
                       f"+{ENCLOSURE_PAD:g} m",
        "box_fit": "min(link-frame AABB, trimesh.bounds.oriented_bounds)",
        "box_rule": f"static links only; box if volume <= {box_factor} x capsule volume",
        "links_without_collision_geometry": skipped,
    }
    model = CollisionModel(robot, bodies, {}, {}, provenance, {})
    kw = {}
    if samples is not None:
        kw["samples"] = samples
    if margin is not None:
        kw["margin"] = margin
    say(f"sampling self-collision pairs ({kw.get('samples', sc.DEFAULT_SAMPLES)} samples)")
    kept, excluded, record = sc.derive_pair_sets(arms, model, seed=seed, **kw)
    return CollisionModel(robot, bodies, kept, excluded, provenance, record)
