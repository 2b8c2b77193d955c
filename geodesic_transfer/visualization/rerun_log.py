"""The one module through which all Rerun logging of a transfer run goes.

The maths modules never import rerun; a pipeline stage hands plain numpy arrays to a
:class:`RunRecorder`, which writes ``DIR/recording.rrd`` (atomically: a hidden temporary
file in ``DIR`` is renamed onto ``recording.rrd`` when the recorder closes).

Units: metres, seconds, radians. Rotations/poses are homogeneous ``(4, 4)`` matrices
``T_world_x`` (row-major numpy, rotation in ``[:3, :3]``, translation in ``[:3, 3]``).
Colours are RGB(A) as floats in ``[0, 1]`` or integers in ``[0, 255]``.

Timelines
---------
``motion_time``  duration timeline, seconds from the start of the motion (human and robot
                 trajectories, per-time-step metrics).
``iteration``    sequence timeline, solver iterations (energies, IK residuals).

Entity paths (fixed; ``{variant}`` is e.g. ``baseline``/``ours``, ``{link}`` a URDF link)
--------------------------------------------------------------------------------------------
``/``                                       ViewCoordinates RIGHT_HAND_Z_UP (static)
``human/skeleton``                          LineStrips3D + Points3D per frame (motion_time):
                                            torso-shoulder-elbow-wrist-hand
``human/hand_path``                         LineStrips3D, the whole hand path (static)
``human/segments/boundaries``               Points3D, hand at segment boundaries (static)
``human/keyposes``                          Points3D, key poses (static)
``mapping/keyposes_robot``                  Points3D, key poses in the robot world frame (static)
``mapping/ik/{i}``                          Points3D target+reached, LineStrips3D error (static);
``mapping/ik/{i}/residual``                 Scalars over ``iteration``
``robot/{variant}/links/{link}``            Transform3D per step (motion_time) + Mesh3D (static,
                                            in the link frame)
``robot/{variant}/links/{link}/capsules``   Capsules3D in the link frame (static)
``robot/{variant}/capsules``                Capsules3D in the world frame per step (motion_time)
``robot/{variant}/hand_path``               LineStrips3D, the robot hand path (static)
``world/obstacles/boxes``                   Boxes3D (static)
``world/obstacles/spheres``                 Points3D with radii (static)
``world/obstacles/capsules``                Capsules3D (static)
``metric/{variant}/min_self_distance``      Scalars over motion_time
``metric/{variant}/min_obstacle_distance``  Scalars over motion_time
``metric/{variant}/joint_margin/{joint}``   Scalars over motion_time
``metric/{variant}/barrier/{term}``         Scalars over motion_time
``metric/{variant}/{name}``                 any other per-step scalar
``solver/{variant}/energy``                 Scalars over iteration
``solver/{variant}/{name}``                 any other per-iteration scalar
``scores``                                  TextDocument (markdown table, static)
``run/status``                              TextDocument: "complete" or the error (static)

Per-step series are sent with ``send_columns`` (one call per entity), so logging a typical
transfer (3 variants x 424 steps x 25 links) takes well under a second.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from geodesic_transfer.errors import RecordingError

APPLICATION_ID = "geodesic-transfer"
RECORDING_FILENAME = "recording.rrd"
MOTION_TIME = "motion_time"
ITERATION = "iteration"
TIMELINES = (MOTION_TIME, ITERATION)

ENTITY_PATHS: dict[str, str] = {
    "human_skeleton": "human/skeleton",
    "human_hand_path": "human/hand_path",
    "human_segment_boundaries": "human/segments/boundaries",
    "human_keyposes": "human/keyposes",
    "mapping_keyposes_robot": "mapping/keyposes_robot",
    "mapping_ik": "mapping/ik/{i}",
    "mapping_ik_residual": "mapping/ik/{i}/residual",
    "robot_link": "robot/{variant}/links/{link}",
    "robot_link_capsules": "robot/{variant}/links/{link}/capsules",
    "robot_capsules": "robot/{variant}/capsules",
    "robot_hand_path": "robot/{variant}/hand_path",
    "obstacle_boxes": "world/obstacles/boxes",
    "obstacle_spheres": "world/obstacles/spheres",
    "obstacle_capsules": "world/obstacles/capsules",
    "min_self_distance": "metric/{variant}/min_self_distance",
    "min_obstacle_distance": "metric/{variant}/min_obstacle_distance",
    "joint_margin": "metric/{variant}/joint_margin/{joint}",
    "barrier": "metric/{variant}/barrier/{term}",
    "metric": "metric/{variant}/{name}",
    "solver_energy": "solver/{variant}/energy",
    "solver_scalar": "solver/{variant}/{name}",
    "scores": "scores",
    "status": "run/status",
}

# Colours (RGBA uint8): human, then one per variant in order of first use.
HUMAN_COLOR = (230, 140, 40, 255)
VARIANT_COLORS = (
    (40, 120, 220, 255),
    (200, 50, 50, 255),
    (40, 170, 80, 255),
    (150, 80, 200, 255),
    (120, 120, 120, 255),
)
OBSTACLE_COLOR = (200, 60, 60, 110)


def _part(name: Any) -> str:
    """One entity-path part; characters Rerun treats specially ('/', spaces, ...) are escaped."""
    text = str(name)
    if not text:
        raise RecordingError("an entity-path part (variant, link, joint or term name) is empty.")
    return rr.escape_entity_path_part(text)


def entity_path(key: str, **fields: Any) -> str:
    """The entity path ``ENTITY_PATHS[key]`` with its ``{fields}`` filled (and escaped)."""
    try:
        template = ENTITY_PATHS[key]
    except KeyError:
        raise RecordingError(f"unknown entity-path key '{key}'; known keys: {', '.join(ENTITY_PATHS)}") from None
    try:
        return template.format(**{k: _part(v) for k, v in fields.items()})
    except KeyError as error:
        raise RecordingError(f"entity path '{template}' needs the field {error}.") from None


# --------------------------------------------------------------------------- helpers


def _array(value: Any, name: str, tail: tuple[int, ...], ndim: int | None = None) -> np.ndarray:
    """float64 array whose trailing dims are ``tail`` (``-1`` = any), finite."""
    arr = np.asarray(value, dtype=np.float64)
    if ndim is not None and arr.ndim != ndim:
        raise RecordingError(f"{name} must have {ndim} dimensions (trailing shape {tail}), got shape {arr.shape}.")
    if tail:
        ok = arr.ndim >= len(tail) and all(
            t == -1 or s == t for s, t in zip(arr.shape[arr.ndim - len(tail) :], tail, strict=True)
        )
        if not ok:
            raise RecordingError(f"{name} must have trailing shape {tail}, got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise RecordingError(f"{name} has NaN or infinite values; only finite values can be logged.")
    return arr


def _times(times: Any, n: int | None = None, name: str = "times") -> np.ndarray:
    t = _array(times, name, (), ndim=1)
    if n is not None and len(t) != n:
        raise RecordingError(f"{name} has {len(t)} entries but the data has {n} time steps.")
    return t


def _color(color: Any, default=(200, 200, 200, 255)) -> np.ndarray:
    """RGBA uint8 of one colour (floats in [0, 1] or ints in [0, 255]); ``(N, 3|4)`` per element."""
    if color is None:
        color = default
    c = np.asarray(color)
    if c.shape[-1] not in (3, 4):
        raise RecordingError(f"a colour needs 3 or 4 channels (RGB or RGBA), got shape {c.shape}.")
    if np.issubdtype(c.dtype, np.floating) and c.size and float(np.max(c)) <= 1.0:
        c = np.round(np.clip(c, 0.0, 1.0) * 255.0)
    c = np.clip(c, 0, 255).astype(np.uint8)
    if c.shape[-1] == 3:
        c = np.concatenate([c, np.full(c.shape[:-1] + (1,), 255, np.uint8)], axis=-1)
    return c


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` -> unit quaternions ``(..., 4)`` as x, y, z, w."""
    R = np.asarray(R, dtype=np.float64)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    w2 = np.maximum(0.0, 1.0 + m00 + m11 + m22)
    x2 = np.maximum(0.0, 1.0 + m00 - m11 - m22)
    y2 = np.maximum(0.0, 1.0 - m00 + m11 - m22)
    z2 = np.maximum(0.0, 1.0 - m00 - m11 + m22)
    q = 0.5 * np.sqrt(np.stack([x2, y2, z2, w2], axis=-1))
    q[..., 0] = np.copysign(q[..., 0], R[..., 2, 1] - R[..., 1, 2])
    q[..., 1] = np.copysign(q[..., 1], R[..., 0, 2] - R[..., 2, 0])
    q[..., 2] = np.copysign(q[..., 2], R[..., 1, 0] - R[..., 0, 1])
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _z_to_direction_quaternion(d: np.ndarray) -> np.ndarray:
    """Quaternions (x, y, z, w) rotating +z onto the unit vectors ``d`` (..., 3)."""
    z = np.array([0.0, 0.0, 1.0])
    xyz = np.cross(np.broadcast_to(z, d.shape), d)
    w = 1.0 + d[..., 2]
    q = np.concatenate([xyz, w[..., None]], axis=-1)
    flipped = w < 1e-9  # d = -z: half a turn about x
    q[flipped] = (1.0, 0.0, 0.0, 0.0)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def capsules_from_segments(p0: Any, p1: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments ``p0``, ``p1`` (..., 3) -> Capsules3D ``(lengths, translations, quaternions)``."""
    a = np.asarray(p0, dtype=np.float64)
    b = np.asarray(p1, dtype=np.float64)
    d = b - a
    length = np.linalg.norm(d, axis=-1)
    unit = np.where(length[..., None] > 1e-12, d / np.maximum(length, 1e-12)[..., None], [0, 0, 1])
    return length, a, _z_to_direction_quaternion(unit)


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


# --------------------------------------------------------------------------- meshes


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
    vertices = _array(value[0], f"{name} vertices", (3,), ndim=2)
    faces = np.asarray(value[1])
    if faces.ndim != 2 or faces.shape[1] != 3 or not np.issubdtype(faces.dtype, np.integer):
        raise RecordingError(f"{name} faces must be integer (F, 3), got {faces.dtype} {faces.shape}.")
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise RecordingError(f"{name} faces index vertices outside 0..{len(vertices) - 1}.")
    color = _color(value[2] if len(value) > 2 else None)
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
    import hashlib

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
        mesh = trimesh.load(filename, force="mesh", process=False)
    except Exception as error:  # trimesh raises many kinds
        raise RecordingError(f"could not load the mesh file '{filename}': {error}") from error
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    v, f, _ = decimate_mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), max_faces)
    if cached is not None:
        try:
            cached.parent.mkdir(parents=True, exist_ok=True)
            tmp = cached.with_name(f".{cached.name}.{os.getpid()}.tmp.npz")
            np.savez(tmp, vertices=v, faces=f)
            os.replace(tmp, cached)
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
            triangles, which keeps a recording of the robot small (ARMAR-6: ~270k -> ~100k
            faces at 5000). Decimated files are cached in memory and on disk
            (:func:`mesh_cache_dir`), so only the first load of a robot is slow (~3 s).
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
        color = _color(rgba if rgba is not None else default_color)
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
    """Link meshes of a ``RobotArm`` or ``UrdfModel`` (anything with ``.urdf`` or ``.links``)."""
    urdf = getattr(robot, "urdf", robot)
    return load_link_meshes(urdf_visual_entries(urdf, kind=kind), max_faces_per_link=max_faces_per_link)


# --------------------------------------------------------------------------- recorder


def _default_blueprint():
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                name="scene",
                origin="/",
                contents=["+ /human/**", "+ /robot/**", "+ /world/**", "+ /mapping/**"],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(name="metrics", origin="/metric"),
                rrb.TimeSeriesView(name="solver", origin="/solver"),
                rrb.TextDocumentView(name="scores", origin="/scores"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=False,
    )


class RunRecorder:
    """Record one transfer run to ``out_dir/recording.rrd``.

    Use as a context manager (``with RunRecorder(run_dir) as rec: ...``) or call
    :meth:`close`. Data goes to a hidden temporary file next to the target, which is renamed
    onto ``recording.rrd`` on close, so a reader never sees a half-written recording. If the
    ``with`` block raises, the (valid) partial recording is still saved, with the error in
    ``run/status``. ``enabled=False`` (or ``out_dir=None``) makes every method a no-op.
    """

    def __init__(
        self,
        out_dir: str | os.PathLike | None,
        *,
        filename: str = RECORDING_FILENAME,
        application_id: str = APPLICATION_ID,
        recording_name: str | None = None,
        blueprint: bool = True,
        enabled: bool = True,
    ):
        self.enabled = bool(enabled and out_dir is not None)
        self.path = None if out_dir is None else Path(out_dir) / filename
        self.variants: list[str] = []
        self._closed = False
        self.rec: rr.RecordingStream | None = None
        if not self.enabled:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
        self.rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
        self.rec.save(self._tmp, default_blueprint=_default_blueprint() if blueprint else None)
        if recording_name:
            self.rec.send_recording_name(recording_name)
        self.rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    # -- lifecycle -------------------------------------------------------------------
    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        status = "complete" if exc is None else f"aborted: {exc_type.__name__}: {exc}"
        self.close(status=status)

    def close(self, status: str = "complete") -> Path | None:
        """Finish the file, move it onto ``recording.rrd``; returns its path (None: disabled)."""
        if not self.enabled or self._closed:
            return self.path if self.enabled else None
        self._closed = True
        try:
            self.rec.log(
                ENTITY_PATHS["status"],
                rr.TextDocument(f"**run status:** {status}", media_type=rr.MediaType.MARKDOWN),
                static=True,
            )
            self.rec.flush()
            self.rec.disconnect()  # finalizes the file sink (writes the footer)
            os.replace(self._tmp, self.path)
        except BaseException:
            self._tmp.unlink(missing_ok=True)
            raise
        return self.path

    def __del__(self):  # a recorder dropped without close() still saves what it logged
        if getattr(self, "enabled", False) and not getattr(self, "_closed", True):
            try:
                self.close(status="incomplete: the recorder was never closed")
            except Exception:
                tmp = getattr(self, "_tmp", None)
                if tmp is not None:
                    tmp.unlink(missing_ok=True)

    def _active(self) -> bool:
        if self._closed:
            raise RecordingError(f"the recording '{self.path}' is already closed; log before close().")
        return self.enabled

    def _variant(self, variant: str) -> str:
        variant = str(variant)
        if variant not in self.variants:
            self.variants.append(variant)
        return variant

    def variant_color(self, variant: str) -> tuple[int, int, int, int]:
        """Colour of a variant (by order of first use)."""
        i = self.variants.index(self._variant(variant))
        return VARIANT_COLORS[i % len(VARIANT_COLORS)]

    def _send(self, path: str, index: rr.TimeColumn, columns) -> None:
        self.rec.send_columns(path, indexes=[index], columns=columns)

    @staticmethod
    def _motion_index(times: np.ndarray) -> rr.TimeColumn:
        return rr.TimeColumn(MOTION_TIME, duration=times)

    @staticmethod
    def _iteration_index(iterations: np.ndarray) -> rr.TimeColumn:
        return rr.TimeColumn(ITERATION, sequence=iterations.astype(np.int64))

    # -- generic ---------------------------------------------------------------------
    def log_static(self, path: str, archetype: Any) -> None:
        """Log any archetype statically at ``path`` (escape hatch; prefer the methods below)."""
        if self._active():
            self.rec.log(path, archetype, static=True)

    def log_at(self, path: str, archetype: Any, *, time: float | None = None, iteration: int | None = None) -> None:
        """Log one archetype at ``motion_time=time`` (s) and/or ``iteration``."""
        if not self._active():
            return
        if time is None and iteration is None:
            raise RecordingError("log_at needs time= (seconds) or iteration=; use log_static else.")
        self.rec.reset_time()
        if time is not None:
            self.rec.set_time(MOTION_TIME, duration=float(time))
        if iteration is not None:
            self.rec.set_time(ITERATION, sequence=int(iteration))
        self.rec.log(path, archetype)
        self.rec.reset_time()

    def log_scalars(
        self,
        path: str,
        values: Any,
        *,
        times: Any = None,
        iterations: Any = None,
        name: str | None = None,
        color: Any = None,
    ) -> None:
        """A scalar series ``values`` (N,) over ``times`` (N,) s or ``iterations`` (N,) ints."""
        if not self._active():
            return
        v = _array(values, f"values of '{path}'", (), ndim=1)
        if (times is None) == (iterations is None):
            raise RecordingError(f"scalars of '{path}' need exactly one of times= or iterations=.")
        if times is not None:
            index = self._motion_index(_times(times, len(v)))
        else:
            index = self._iteration_index(_times(iterations, len(v), "iterations"))
        if name is not None or color is not None:
            self.rec.log(
                path,
                rr.SeriesLines(names=name, colors=None if color is None else _color(color)),
                static=True,
            )
        self._send(path, index, rr.Scalars.columns(scalars=v))

    def log_text(self, path: str, markdown: str) -> None:
        if self._active():
            self.rec.log(path, rr.TextDocument(markdown, media_type=rr.MediaType.MARKDOWN), static=True)

    # -- human -----------------------------------------------------------------------
    def log_human_skeleton(
        self,
        times: Any,
        points: Any,
        *,
        strips: Sequence[Sequence[int]] | None = None,
        labels: Sequence[str] | None = None,
        color: Any = HUMAN_COLOR,
        radius: float = 0.01,
    ) -> None:
        """The human arm per frame at ``human/skeleton``.

        Args:
            times: (T,) s.
            points: (T, J, 3) m, e.g. J = torso, shoulder, elbow, wrist, hand (world frame).
            strips: index lists of the polylines drawn per frame (default: one polyline
                through all J points in order).
            labels: J joint names, shown at the points.
        """
        if not self._active():
            return
        p = _array(points, "skeleton points", (-1, 3), ndim=3)
        t = _times(times, len(p))
        T, J = p.shape[:2]
        strips = [list(range(J))] if strips is None else [list(s) for s in strips]
        for s in strips:
            if not s or min(s) < 0 or max(s) >= J:
                raise RecordingError(f"skeleton strip {s} indexes points outside 0..{J - 1}.")
        path = ENTITY_PATHS["human_skeleton"]
        c = _color(color)
        all_strips = [p[:, s].astype(np.float32) for s in strips]  # each (T, len(s), 3)
        per_frame = [a[i] for i in range(T) for a in all_strips]
        self.rec.log(path, rr.LineStrips3D.from_fields(colors=c, radii=radius * 0.6), static=True)
        static_points: dict[str, Any] = {"colors": c, "radii": radius}
        if labels is not None:
            if len(labels) != J:
                raise RecordingError(f"skeleton labels has {len(labels)} names for {J} points.")
            static_points["labels"] = list(labels)
            static_points["show_labels"] = False
        self.rec.log(path, rr.Points3D.from_fields(**static_points), static=True)
        index = self._motion_index(t)
        self._send(
            path,
            index,
            rr.LineStrips3D.columns(strips=per_frame).partition([len(strips)] * T),
        )
        self._send(
            path,
            index,
            rr.Points3D.columns(positions=p.reshape(-1, 3).astype(np.float32)).partition([J] * T),
        )

    def log_human_hand_path(self, points: Any, *, color: Any = HUMAN_COLOR, radius=0.004) -> None:
        """The whole human hand path (T, 3) m as one static line at ``human/hand_path``."""
        self._log_path(ENTITY_PATHS["human_hand_path"], points, color, radius, "human hand path")

    def log_segment_boundaries(
        self,
        points: Any,
        *,
        labels: Sequence[str] | None = None,
        color: Any = (250, 220, 40, 255),
        radius: float = 0.015,
    ) -> None:
        """Hand positions (K, 3) m at segment boundaries, ``human/segments/boundaries``."""
        self._log_points(ENTITY_PATHS["human_segment_boundaries"], points, labels, color, radius)

    def log_human_keyposes(
        self,
        points: Any,
        *,
        labels: Sequence[str] | None = None,
        color: Any = HUMAN_COLOR,
        radius: float = 0.02,
    ) -> None:
        """Key-pose hand positions (K, 3) m, ``human/keyposes``."""
        self._log_points(ENTITY_PATHS["human_keyposes"], points, labels, color, radius)

    # -- mapping ---------------------------------------------------------------------
    def log_keyposes_robot(
        self,
        points: Any,
        *,
        labels: Sequence[str] | None = None,
        color: Any = (60, 200, 220, 255),
        radius: float = 0.02,
    ) -> None:
        """Key poses mapped into the robot world frame (K, 3) m, ``mapping/keyposes_robot``."""
        self._log_points(ENTITY_PATHS["mapping_keyposes_robot"], points, labels, color, radius)

    def log_ik(self, i: int, target: Any, reached: Any, *, residuals: Any = None, label: str | None = None) -> None:
        """IK of key pose ``i``: target and reached hand positions (3,) m at ``mapping/ik/{i}``,
        joined by a line, and optionally its residual per solver iteration (N,)."""
        if not self._active():
            return
        a = _array(target, "IK target", (3,), ndim=1)
        b = _array(reached, "IK reached position", (3,), ndim=1)
        path = entity_path("mapping_ik", i=int(i))
        err = float(np.linalg.norm(b - a))
        name = label or f"key pose {i}"
        self.rec.log(
            path,
            rr.Points3D(
                [a, b],
                colors=[(60, 200, 220, 255), (40, 120, 220, 255)],
                radii=0.012,
                labels=[f"{name} target", f"{name} reached ({err * 1000:.1f} mm)"],
                show_labels=False,
            ),
            rr.LineStrips3D([[a, b]], colors=(230, 60, 60, 255), radii=0.003),
            static=True,
        )
        if residuals is not None:
            r = _array(residuals, "IK residuals", (), ndim=1)
            self.log_scalars(entity_path("mapping_ik_residual", i=int(i)), r, iterations=np.arange(len(r)))

    # -- robot -----------------------------------------------------------------------
    def log_robot_meshes(self, variant: str, link_meshes: Mapping[str, Any]) -> None:
        """Static visual meshes of ``variant``'s links, ``robot/{variant}/links/{link}``.

        ``link_meshes``: link -> :class:`LinkMesh` or ``(vertices (V,3), faces (F,3), color)``,
        vertices in the LINK frame (see :func:`load_link_meshes`). Log the poses with
        :meth:`log_robot_trajectory`.
        """
        if not self._active():
            return
        variant = self._variant(variant)
        for link, value in link_meshes.items():
            mesh = as_link_mesh(value, f"mesh of link '{link}'")
            normals = mesh.normals if mesh.normals is not None else vertex_normals(mesh.vertices, mesh.faces)
            color = np.asarray(mesh.color)
            kwargs: dict[str, Any] = {}
            if color.ndim == 2:
                kwargs["vertex_colors"] = color
            else:
                kwargs["albedo_factor"] = color
            self.rec.log(
                entity_path("robot_link", variant=variant, link=link),
                rr.Mesh3D(
                    vertex_positions=mesh.vertices.astype(np.float32),
                    triangle_indices=mesh.faces.astype(np.uint32),
                    vertex_normals=normals.astype(np.float32),
                    **kwargs,
                ),
                static=True,
            )

    def log_robot_trajectory(self, variant: str, times: Any, link_transforms: Mapping[str, Any]) -> None:
        """Link poses over time: ``link_transforms`` link -> ``T_world_link`` (T, 4, 4),
        ``times`` (T,) s; one Transform3D per step at ``robot/{variant}/links/{link}``."""
        if not self._active():
            return
        variant = self._variant(variant)
        t = None
        for link, T_all in link_transforms.items():
            T = _array(T_all, f"transforms of link '{link}'", (4, 4), ndim=3)
            if t is None:
                t = _times(times, len(T))
                index = self._motion_index(t)
            elif len(T) != len(t):
                raise RecordingError(f"link '{link}' has {len(T)} transforms but times has {len(t)} entries.")
            self._send(
                entity_path("robot_link", variant=variant, link=link),
                index,
                rr.Transform3D.columns(
                    translation=T[:, :3, 3].astype(np.float32),
                    quaternion=rotation_to_quaternion(T[:, :3, :3]).astype(np.float32),
                ),
            )

    def log_link_capsules(
        self,
        variant: str,
        capsules: Mapping[str, Sequence[tuple]],
        *,
        color: Any = (255, 170, 0, 90),
    ) -> None:
        """Collision capsules fixed to links (static, they follow the link transforms).

        ``capsules``: link -> list of ``(p0 (3,), p1 (3,), radius)`` in the LINK frame (m).
        """
        if not self._active():
            return
        variant = self._variant(variant)
        for link, items in capsules.items():
            if not len(items):
                continue
            p0 = _array([c[0] for c in items], f"capsule p0 of '{link}'", (3,), ndim=2)
            p1 = _array([c[1] for c in items], f"capsule p1 of '{link}'", (3,), ndim=2)
            r = _array([c[2] for c in items], f"capsule radius of '{link}'", (), ndim=1)
            lengths, trans, quats = capsules_from_segments(p0, p1)
            self.rec.log(
                entity_path("robot_link_capsules", variant=variant, link=link),
                rr.Capsules3D(
                    lengths=lengths,
                    radii=r,
                    translations=trans,
                    quaternions=quats,
                    colors=_color(color),
                ),
                static=True,
            )

    def log_capsules(
        self,
        variant: str,
        times: Any,
        p0: Any,
        p1: Any,
        radii: Any,
        *,
        labels: Sequence[str] | None = None,
        color: Any = (255, 170, 0, 90),
    ) -> None:
        """World-frame capsules over time at ``robot/{variant}/capsules``: ``p0``, ``p1``
        (T, K, 3) m segment end points, ``radii`` (K,) m, ``times`` (T,) s."""
        if not self._active():
            return
        variant = self._variant(variant)
        a = _array(p0, "capsule p0", (-1, 3), ndim=3)
        b = _array(p1, "capsule p1", (-1, 3), ndim=3)
        if a.shape != b.shape:
            raise RecordingError(f"capsule p0 {a.shape} and p1 {b.shape} differ in shape.")
        T, K = a.shape[:2]
        r = _array(radii, "capsule radii", (), ndim=1)
        if len(r) != K:
            raise RecordingError(f"capsule radii has {len(r)} entries for {K} capsules.")
        t = _times(times, T)
        path = entity_path("robot_capsules", variant=variant)
        static: dict[str, Any] = {"radii": r, "colors": _color(color)}
        if labels is not None:
            static["labels"] = list(labels)
            static["show_labels"] = False
        self.rec.log(path, rr.Capsules3D.from_fields(**static), static=True)
        lengths, trans, quats = capsules_from_segments(a.reshape(-1, 3), b.reshape(-1, 3))
        self._send(
            path,
            self._motion_index(t),
            rr.Capsules3D.columns(
                lengths=lengths.astype(np.float32),
                translations=trans.astype(np.float32),
                quaternions=quats.astype(np.float32),
            ).partition([K] * T),
        )

    def log_robot_hand_path(self, variant: str, points: Any, *, color: Any = None, radius: float = 0.004) -> None:
        """The robot hand path (T, 3) m, world frame, static line ``robot/{variant}/hand_path``."""
        if not self._active():
            return
        variant = self._variant(variant)
        c = self.variant_color(variant) if color is None else color
        self._log_path(
            entity_path("robot_hand_path", variant=variant),
            points,
            c,
            radius,
            f"{variant} hand path",
        )

    # -- world -----------------------------------------------------------------------
    def log_obstacles(
        self,
        *,
        boxes: Sequence[tuple] | None = None,
        spheres: Sequence[tuple] | None = None,
        capsules: Sequence[tuple] | None = None,
        labels: Mapping[str, Sequence[str]] | None = None,
        color: Any = OBSTACLE_COLOR,
    ) -> None:
        """Static obstacles in the world frame (m).

        ``boxes``: ``(center (3,), half_size (3,), R (3, 3) or None)``;
        ``spheres``: ``(center (3,), radius)``; ``capsules``: ``(p0 (3,), p1 (3,), radius)``.
        ``labels``: optional names per kind, e.g. ``{"boxes": ["table"]}``.
        """
        if not self._active():
            return
        labels = labels or {}
        c = _color(color)
        if boxes:
            centers = _array([b[0] for b in boxes], "box centers", (3,), ndim=2)
            half = _array([b[1] for b in boxes], "box half sizes", (3,), ndim=2)
            R = np.stack([np.eye(3) if len(b) < 3 or b[2] is None else np.asarray(b[2], float) for b in boxes])
            self.rec.log(
                ENTITY_PATHS["obstacle_boxes"],
                rr.Boxes3D(
                    centers=centers,
                    half_sizes=half,
                    quaternions=rotation_to_quaternion(R),
                    colors=c,
                    fill_mode="solid",
                    labels=labels.get("boxes"),
                ),
                static=True,
            )
        if spheres:
            centers = _array([s[0] for s in spheres], "sphere centers", (3,), ndim=2)
            radii = _array([s[1] for s in spheres], "sphere radii", (), ndim=1)
            self.rec.log(
                ENTITY_PATHS["obstacle_spheres"],
                rr.Points3D(centers, radii=radii, colors=c, labels=labels.get("spheres")),
                static=True,
            )
        if capsules:
            p0 = _array([s[0] for s in capsules], "capsule p0", (3,), ndim=2)
            p1 = _array([s[1] for s in capsules], "capsule p1", (3,), ndim=2)
            radii = _array([s[2] for s in capsules], "capsule radii", (), ndim=1)
            lengths, trans, quats = capsules_from_segments(p0, p1)
            self.rec.log(
                ENTITY_PATHS["obstacle_capsules"],
                rr.Capsules3D(
                    lengths=lengths,
                    radii=radii,
                    translations=trans,
                    quaternions=quats,
                    colors=c,
                    labels=labels.get("capsules"),
                ),
                static=True,
            )

    # -- metrics & solver ------------------------------------------------------------
    def log_metric(self, variant: str, name: str, times: Any, values: Any) -> None:
        """Any per-step scalar (T,) over ``times`` (T,) s at ``metric/{variant}/{name}``."""
        if self._active():
            variant = self._variant(variant)
            self.log_scalars(
                f"metric/{_part(variant)}/{name}",
                values,
                times=times,
                color=self.variant_color(variant),
            )

    def log_min_self_distance(self, variant: str, times: Any, values: Any) -> None:
        """Minimum self-collision distance (T,) m over ``times`` (T,) s."""
        self.log_metric(variant, "min_self_distance", times, values)

    def log_min_obstacle_distance(self, variant: str, times: Any, values: Any) -> None:
        """Minimum robot-obstacle distance (T,) m over ``times`` (T,) s."""
        self.log_metric(variant, "min_obstacle_distance", times, values)

    def log_joint_margins(self, variant: str, times: Any, margins: Mapping[str, Any]) -> None:
        """Distance to the nearest joint limit, joint -> (T,) rad (or m), over ``times`` (T,) s."""
        if not self._active():
            return
        for joint, values in margins.items():
            self.log_scalars(
                entity_path("joint_margin", variant=self._variant(variant), joint=joint),
                values,
                times=times,
                name=str(joint),
            )

    def log_barriers(self, variant: str, times: Any, terms: Mapping[str, Any]) -> None:
        """Barrier/metric terms, term -> (T,) values, over ``times`` (T,) s."""
        if not self._active():
            return
        for term, values in terms.items():
            self.log_scalars(
                entity_path("barrier", variant=self._variant(variant), term=term),
                values,
                times=times,
                name=str(term),
            )

    def log_solver_energy(self, variant: str, energies: Any, iterations: Any = None) -> None:
        """Path energy per solver iteration (N,) at ``solver/{variant}/energy``."""
        self.log_solver_scalar(variant, "energy", energies, iterations)

    def log_solver_scalar(self, variant: str, name: str, values: Any, iterations: Any = None) -> None:
        """Any per-iteration solver scalar (N,) (iterations default 0..N-1)."""
        if not self._active():
            return
        variant = self._variant(variant)
        v = np.asarray(values, dtype=np.float64).reshape(-1)
        it = np.arange(len(v)) if iterations is None else iterations
        self.log_scalars(f"solver/{_part(variant)}/{name}", v, iterations=it, color=self.variant_color(variant))

    def log_scores(self, scores: str | Mapping[str, Mapping[str, Any]], *, title: str = "Scores") -> None:
        """The scores table at ``scores``: a markdown string, or variant -> {score: value}."""
        if not self._active():
            return
        self.log_text(
            ENTITY_PATHS["scores"],
            scores if isinstance(scores, str) else scores_markdown(scores, title=title),
        )

    # -- internals -------------------------------------------------------------------
    def _log_points(self, path, points, labels, color, radius) -> None:
        if not self._active():
            return
        p = _array(points, f"points of '{path}'", (3,), ndim=2)
        if labels is not None and len(labels) != len(p):
            raise RecordingError(f"'{path}' has {len(labels)} labels for {len(p)} points.")
        self.rec.log(
            path,
            rr.Points3D(
                p,
                colors=_color(color),
                radii=radius,
                labels=None if labels is None else list(labels),
            ),
            static=True,
        )

    def _log_path(self, path, points, color, radius, what) -> None:
        if not self._active():
            return
        p = _array(points, what, (3,), ndim=2)
        self.rec.log(path, rr.LineStrips3D([p], colors=_color(color), radii=radius), static=True)


def _fmt(value: Any) -> str:
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        v = float(value)
        return f"{v:.4g}" if np.isfinite(v) else str(v)
    return str(value)


def scores_markdown(scores: Mapping[str, Mapping[str, Any]], *, title: str = "Scores") -> str:
    """A markdown table, one row per variant, one column per score (union, first-seen order)."""
    columns: list[str] = []
    for row in scores.values():
        columns += [k for k in row if k not in columns]
    lines = [
        f"## {title}",
        "",
        "| variant | " + " | ".join(columns) + " |",
        "|---|" + "---:|" * len(columns),
    ]
    for variant, row in scores.items():
        lines.append(f"| {variant} | " + " | ".join(_fmt(row.get(c, "")) for c in columns) + " |")
    return "\n".join(lines) + "\n"
