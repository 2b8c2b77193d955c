"""Link meshes for the 3-D views: loading a URDF's visual (or collision) geometry,
decimating it to a face budget (cached on disk), and vertex normals.

A :class:`LinkMesh` is in its LINK frame; poses come from the kinematics.
"""

from __future__ import annotations

import hashlib
import io
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, cast

import numpy as np

from geodesic_transfer.errors import RecordingError
from geodesic_transfer.files import write_atomic
from geodesic_transfer.visualization.entities import as_array, as_color


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (V, 3), unit length (zero for unused vertices)."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)


@dataclass(frozen=True)
class LinkMesh:
    """A link's visual mesh in the LINK frame.

    ``vertices`` (V, 3) m, ``faces`` (F, 3) vertex indices, ``color`` RGBA (4,) for the whole
    mesh or (V, 4) per vertex, ``normals`` (V, 3) or None (computed when logged).
    A plain tuple ``(vertices, faces, color)`` is accepted wherever a LinkMesh is.
    """

    vertices: np.ndarray
    faces: np.ndarray
    color: np.ndarray
    normals: np.ndarray | None = None

    @property
    def num_faces(self) -> int:
        return int(len(self.faces))


def as_link_mesh(value: Any, name: str = "mesh") -> LinkMesh:
    """A LinkMesh from a LinkMesh or a ``(vertices, faces[, color[, normals]])`` tuple."""
    if isinstance(value, LinkMesh):
        return value
    if not isinstance(value, Sequence) or not 2 <= len(value) <= 4:
        raise RecordingError(f"{name} must be a LinkMesh or a tuple (vertices (V,3), faces (F,3), color).")
    vertices = as_array(value[0], f"{name} vertices", (3,), ndim=2)
    faces = np.asarray(value[1])
    if faces.ndim != 2 or faces.shape[1] != 3 or not np.issubdtype(faces.dtype, np.integer):
        raise RecordingError(f"{name} faces must be integer (F, 3), got {faces.dtype} {faces.shape}.")
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise RecordingError(f"{name} faces index vertices outside 0..{len(vertices) - 1}.")
    color = as_color(value[2] if len(value) > 2 else None)
    normals = None if len(value) < 4 or value[3] is None else np.asarray(value[3], np.float64)
    return LinkMesh(vertices, faces.astype(np.int64), color, normals)


def _row_keys(rows: np.ndarray) -> np.ndarray:
    """One int64 per row of a non-negative int array (N, 3), equal iff the rows are equal."""
    if len(rows) == 0:
        return np.zeros(0, np.int64)
    dims = rows.max(axis=0).astype(np.int64) + 1
    if float(dims[0]) * float(dims[1]) * float(dims[2]) < 2**62:
        return rows[:, 0] + dims[0] * (rows[:, 1] + dims[1] * rows[:, 2])
    return np.unique(rows, axis=0, return_inverse=True)[1].reshape(-1)


def decimate_mesh(
    vertices: np.ndarray, faces: np.ndarray, max_faces: int, colors: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Vertex-clustering decimation to at most ``max_faces`` triangles (numpy only).

    Vertices are snapped to a cubic grid whose cell size is searched so the mesh keeps as
    many faces as allowed; each cell becomes the mean of its vertices, collapsed and duplicate
    triangles are dropped. ``colors`` (V, 4) per vertex are carried along. Returns
    ``(vertices, faces, colors)``, unchanged when the mesh is small enough.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if len(f) <= max_faces:
        return v, f, colors
    lo_corner = v.min(axis=0)
    extent = float(np.max(v.max(axis=0) - lo_corner)) or 1.0

    def cluster(cell: float):
        keys = _row_keys(np.floor((v - lo_corner) / cell).astype(np.int64))
        _, inverse = np.unique(keys, return_inverse=True)
        n = int(inverse.max()) + 1
        nf = inverse[f]
        keep = (nf[:, 0] != nf[:, 1]) & (nf[:, 1] != nf[:, 2]) & (nf[:, 0] != nf[:, 2])
        nf = nf[keep]
        _, first = np.unique(_row_keys(np.sort(nf, axis=1)), return_index=True)
        return inverse, n, nf[np.sort(first)]

    lo, hi = extent * 1e-4, extent * 0.5
    best = cluster(hi)
    for _ in range(16):
        mid = float(np.sqrt(lo * hi))
        result = cluster(mid)
        if len(result[2]) > max_faces:
            lo = mid
        else:
            hi, best = mid, result
        if hi / lo < 1.04:
            break
    inverse, n, nf = best
    counts = np.bincount(inverse, minlength=n)[:, None]
    nv = np.stack([np.bincount(inverse, v[:, k], n) for k in range(3)], axis=1) / counts
    used = np.zeros(n, bool)
    used[nf.reshape(-1)] = True
    remap = np.cumsum(used) - 1
    nc = None
    if colors is not None:
        nc = np.zeros((n, colors.shape[1]), colors.dtype)
        nc[inverse] = colors
        nc = nc[used]
    return nv[used], remap[nf], nc


MESH_CACHE_VERSION = 1


def mesh_cache_dir() -> Path | None:
    """Disk cache of decimated meshes: ``$GEODESIC_TRANSFER_CACHE`` or
    ``$XDG_CACHE_HOME/geodesic_transfer/meshes`` (``~/.cache``); ``GEODESIC_TRANSFER_CACHE=off``
    disables it."""
    env = os.environ.get("GEODESIC_TRANSFER_CACHE")
    if env is not None:
        return None if env.strip().lower() in ("", "0", "off", "no", "false") else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "geodesic_transfer" / "meshes"


@lru_cache(maxsize=256)
def _decimated_mesh_file(filename: str, max_faces: int) -> tuple[np.ndarray, np.ndarray]:
    """A mesh file's vertices (V, 3) and faces (F, 3), merged and decimated (cached)."""
    stat = Path(filename).stat()
    resolved = Path(filename).resolve()
    key = f"{MESH_CACHE_VERSION}|{resolved}|{stat.st_size}|{stat.st_mtime_ns}|{max_faces}"
    cache = mesh_cache_dir()
    cached = None if cache is None else cache / (hashlib.sha1(key.encode()).hexdigest() + ".npz")
    if cached is not None and cached.is_file():
        try:
            with np.load(cached) as data:
                return data["vertices"], data["faces"]
        except Exception:  # a broken cache entry is rebuilt
            pass
    import trimesh

    try:
        mesh = cast("trimesh.Trimesh", trimesh.load(filename, force="mesh", process=False))  # force="mesh"
    except Exception as error:  # trimesh raises many kinds
        raise RecordingError(f"could not load the mesh file '{filename}': {error}") from error
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    v, f, _ = decimate_mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), max_faces)
    if cached is not None:
        buffer = io.BytesIO()
        np.savez(buffer, vertices=v, faces=f)
        try:
            write_atomic(cached, buffer.getvalue())
        except OSError:  # read-only home: no cache, no harm
            pass
    return v, f


def _primitive_mesh(kind: str, size: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    if kind == "box":
        m = trimesh.creation.box(extents=size)
    elif kind == "cylinder":
        m = trimesh.creation.cylinder(radius=size[0], height=size[1], sections=24)
    elif kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    else:
        raise RecordingError(f"unknown geometry kind '{kind}'; expected mesh, box, cylinder or sphere.")
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)


def load_link_meshes(
    visuals: Iterable[tuple],
    *,
    max_faces_per_link: int = 5000,
    default_color: Any = (0.8, 0.8, 0.8, 1.0),
) -> dict[str, LinkMesh]:
    """Load URDF visual (or collision) meshes with trimesh, one merged LinkMesh per link.

    Args:
        visuals: tuples ``(link, filename, scale (3,), T_link_geom (4, 4), rgba or None)``;
            a primitive instead of a file is ``(link, ("box"|"cylinder"|"sphere", size), ...)``.
            Several entries of one link are merged (per-vertex colours when they differ).
        max_faces_per_link: each link is decimated (vertex clustering) to at most this many
            triangles, which keeps a recording of the robot small (measured, ARMAR-6 right
            arm, 25 links: 311158 -> 102793 faces at 5000). Decimated files are cached in
            memory and on disk (:func:`mesh_cache_dir`), so only the first load of a robot is
            slow (1.4 s measured with the cache off).
    """
    entries = [tuple(e) for e in visuals]
    per_link: dict[str, int] = {}
    for e in entries:
        per_link[str(e[0])] = per_link.get(str(e[0]), 0) + 1
    parts: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
    for link, source, scale, T, rgba in entries:
        budget = max(12, max_faces_per_link // per_link[str(link)])
        if isinstance(source, tuple):
            v, f = _primitive_mesh(source[0], source[1])
        else:
            if not Path(source).is_file():
                raise RecordingError(f"mesh file '{source}' of link '{link}' does not exist.")
            v, f = _decimated_mesh_file(str(source), int(budget))
        T = np.asarray(T, np.float64)
        v = (v * np.asarray(scale, np.float64)) @ T[:3, :3].T + T[:3, 3]
        color = as_color(rgba if rgba is not None else default_color)
        parts.setdefault(str(link), []).append((v, f, color))
    meshes: dict[str, LinkMesh] = {}
    for link, items in parts.items():
        offsets = np.cumsum([0] + [len(v) for v, _, _ in items])
        vertices = np.concatenate([v for v, _, _ in items])
        faces = np.concatenate([f + o for (_, f, _), o in zip(items, offsets, strict=False)])
        colors = np.stack([c for _, _, c in items])
        color = colors[0]
        if len(np.unique(colors, axis=0)) > 1:
            color = np.concatenate([np.tile(c, (len(v), 1)) for v, _, c in items])
        meshes[link] = LinkMesh(vertices, faces, color, vertex_normals(vertices, faces))
    return meshes


def urdf_visual_entries(urdf: Any, *, kind: str = "visual", links: Iterable[str] | None = None):
    """``load_link_meshes`` entries from a parsed URDF (``geodesic_transfer.robot.urdf.UrdfModel``
    or anything with ``links[name].visuals/.collisions`` of ``UrdfGeometry``)."""
    names = list(links) if links is not None else list(urdf.links)
    entries = []
    for name in names:
        link = urdf.links[name]
        for g in link.visuals if kind == "visual" else link.collisions:
            source = g.filename if g.kind == "mesh" else (g.kind, tuple(g.size))
            if source is None:
                continue
            entries.append((name, source, g.scale, g.T_link_geom, g.rgba))
    return entries


def robot_link_meshes(robot: Any, *, kind: str = "visual", max_faces_per_link: int = 5000):
    """Link meshes of a ``RobotArm`` or ``UrdfModel`` (anything with ``.urdf`` or ``.links``):
    every link's ``kind`` ("visual" or "collision") geometry; with "visual", a link without
    visual elements is drawn from its collision geometry (meshes and primitives alike)."""
    urdf = getattr(robot, "urdf", robot)
    entries = urdf_visual_entries(urdf, kind=kind)
    if kind == "visual":
        drawn = {e[0] for e in entries}
        bare = [n for n, link in urdf.links.items() if n not in drawn and link.collisions]
        entries += urdf_visual_entries(urdf, kind="collision", links=bare)
    return load_link_meshes(entries, max_faces_per_link=max_faces_per_link)
