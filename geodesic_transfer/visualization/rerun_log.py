"""The one module through which all Rerun logging of a transfer run goes.

The maths modules never import rerun; a pipeline stage hands plain numpy arrays to a
:class:`RunRecorder`, which writes ``DIR/recording.rrd`` (atomically: a hidden temporary
file in ``DIR`` is renamed onto ``recording.rrd`` when the recorder closes).

Units: metres, seconds, radians. Rotations/poses are homogeneous ``(4, 4)`` matrices
``T_world_x`` (row-major numpy, rotation in ``[:3, :3]``, translation in ``[:3, 3]``).
Colours are RGB(A) as floats in ``[0, 1]`` or integers in ``[0, 255]``.

Timelines and entity paths: :mod:`geodesic_transfer.visualization.entities`; link meshes:
:mod:`geodesic_transfer.visualization.meshes`.

Per-step series are sent with ``send_columns`` (one call per entity), so logging a typical
transfer (3 variants x 424 steps x 25 links) takes well under a second.

It is one concept, hence one module over the usual length: :class:`RunRecorder`, with one
``log_*`` method per kind of entity of a run, kept beside the blueprint that lays those
entities out, so the recording's whole layout reads in one place.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from geodesic_transfer.errors import RecordingError
from geodesic_transfer.evaluation.style import rgba as style_rgba
from geodesic_transfer.visualization.entities import (
    APPLICATION_ID,
    ENTITY_PATHS,
    EXECUTABLE_TIME,
    HUMAN_COLOR,
    ITERATION,
    MOTION_TIME,
    OBSTACLE_COLOR,
    RECORDING_FILENAME,
    as_array,
    as_color,
    as_times,
    capsules_from_segments,
    entity_path,
    rotation_to_quaternion,
)
from geodesic_transfer.visualization.meshes import as_link_mesh, vertex_normals

# --------------------------------------------------------------------------- recorder


def _default_blueprint(variants=()):
    """The layout: the 3-D scene; one plot per unit (distances in m, joint-limit margins in
    rad, barrier values, energies) over the ``variants`` logged; the scores and the run
    status. View contents list each variant's paths: Rerun 0.41's queries take a trailing
    ``/**`` only (no ``*`` inside a path)."""
    import rerun.blueprint as rrb

    def each(*paths):
        return [f"+ /metric/{v}/{p}" for v in variants for p in paths]

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                name="scene",
                origin="/",
                contents=["+ /human/**", "+ /robot/**", "+ /world/**", "+ /mapping/**"],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(
                    name="smallest distances [m]",
                    origin="/metric",
                    contents=each("min_self_distance", "min_obstacle_distance"),
                ),
                rrb.TimeSeriesView(
                    name="joint-limit margins [rad]", origin="/metric", contents=each("joint_margin/**")
                ),
                rrb.TimeSeriesView(name="barrier values", origin="/metric", contents=each("barrier/**")),
                rrb.TimeSeriesView(name="solver energy", origin="/solver"),
                rrb.Horizontal(  # a text view shows one document
                    rrb.TextDocumentView(name="scores", origin="/scores"),
                    rrb.TextDocumentView(name="run status", origin="/run/status"),
                    column_shares=[4, 1],
                ),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=MOTION_TIME),  # the robot's poses live on motion_time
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
        path = None if out_dir is None else Path(out_dir) / filename
        self.path = path
        self.variants: list[str] = []
        self._closed = False
        self.rec: rr.RecordingStream | None = None
        if not self.enabled or path is None:
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
        self.rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
        self.rec.save(self._tmp)
        self._blueprint = blueprint  # sent on close, when the variants are known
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
        assert self.path is not None  # enabled: out_dir was given
        try:
            self._stream.log(
                ENTITY_PATHS["status"],
                rr.TextDocument(f"**run status:** {status}", media_type=rr.MediaType.MARKDOWN),
                static=True,
            )
            if self._blueprint:
                self._stream.send_blueprint(_default_blueprint(self.variants), make_active=True, make_default=True)
            self._stream.flush()
            self._stream.disconnect()  # finalizes the file sink (writes the footer)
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

    @property
    def _stream(self) -> rr.RecordingStream:
        """The open recording stream (only called while enabled)."""
        assert self.rec is not None, "the recorder is disabled"
        return self.rec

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
        """Colour of a variant, the plots' (:func:`~geodesic_transfer.evaluation.style.rgba`):
        fixed for kinetic, exp, inv and collision_ik, else the next other colour by order of
        first use."""
        return style_rgba(self._variant(variant), self.variants)

    def _send(self, path: str, index: rr.TimeColumn, columns) -> None:
        self._stream.send_columns(path, indexes=[index], columns=columns)

    @staticmethod
    def _motion_index(times: np.ndarray, timeline: str = MOTION_TIME) -> rr.TimeColumn:
        # rounded to whole nanoseconds (the SDK truncates): times equal to rounding, such as a
        # human frame and the robot step at it, land on one time point of the timeline
        return rr.TimeColumn(timeline, duration=np.round(np.asarray(times) * 1e9).astype("timedelta64[ns]"))

    @staticmethod
    def _iteration_index(iterations: np.ndarray) -> rr.TimeColumn:
        return rr.TimeColumn(ITERATION, sequence=iterations.astype(np.int64))

    # -- generic ---------------------------------------------------------------------
    def log_scalars(
        self,
        path: str,
        values: Any,
        *,
        times: Any = None,
        iterations: Any = None,
        name: str | None = None,
        color: Any = None,
        timeline: str = MOTION_TIME,
    ) -> None:
        """A scalar series ``values`` (N,) over ``times`` (N,) s (on ``timeline``) or
        ``iterations`` (N,) ints."""
        if not self._active():
            return
        v = as_array(values, f"values of '{path}'", (), ndim=1)
        if (times is None) == (iterations is None):
            raise RecordingError(f"scalars of '{path}' need exactly one of times= or iterations=.")
        if times is not None:
            index = self._motion_index(as_times(times, len(v)), timeline)
        else:
            index = self._iteration_index(as_times(iterations, len(v), "iterations"))
        if name is not None or color is not None:
            self._stream.log(
                path,
                rr.SeriesLines(names=name, colors=None if color is None else as_color(color)),
                static=True,
            )
        self._send(path, index, rr.Scalars.columns(scalars=v))

    def log_text(self, path: str, markdown: str) -> None:
        if self._active():
            self._stream.log(path, rr.TextDocument(markdown, media_type=rr.MediaType.MARKDOWN), static=True)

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
        p = as_array(points, "skeleton points", (-1, 3), ndim=3)
        t = as_times(times, len(p))
        T, J = p.shape[:2]
        strips = [list(range(J))] if strips is None else [list(s) for s in strips]
        for s in strips:
            if not s or min(s) < 0 or max(s) >= J:
                raise RecordingError(f"skeleton strip {s} indexes points outside 0..{J - 1}.")
        path = ENTITY_PATHS["human_skeleton"]
        c = as_color(color)
        all_strips = [p[:, s].astype(np.float32) for s in strips]  # each (T, len(s), 3)
        per_frame = [a[i] for i in range(T) for a in all_strips]
        self._stream.log(path, rr.LineStrips3D.from_fields(colors=c, radii=radius * 0.6), static=True)
        static_points: dict[str, Any] = {"colors": c, "radii": radius}
        if labels is not None:
            if len(labels) != J:
                raise RecordingError(f"skeleton labels has {len(labels)} names for {J} points.")
            static_points["labels"] = list(labels)
            static_points["show_labels"] = False
        self._stream.log(path, rr.Points3D.from_fields(**static_points), static=True)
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
    def log_mapped_hand_path(self, points: Any, *, color: Any = HUMAN_COLOR, radius=0.004) -> None:
        """The human hand path scaled to the robot (T, 3) m, world frame, as one static line
        at ``mapping/human_hand_path`` (the reference of ``hand_path_deviation_m``; the
        ``human/`` entities stay in the MMM lab frame)."""
        self._log_path(ENTITY_PATHS["mapping_hand_path"], points, color, radius, "scaled human hand path")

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
        a = as_array(target, "IK target", (3,), ndim=1)
        b = as_array(reached, "IK reached position", (3,), ndim=1)
        path = entity_path("mapping_ik", i=int(i))
        err = float(np.linalg.norm(b - a))
        name = label or f"key pose {i}"
        self._stream.log(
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
            r = as_array(residuals, "IK residuals", (), ndim=1)
            self.log_scalars(entity_path("mapping_ik_residual", i=int(i)), r, iterations=np.arange(len(r)))

    # -- robot -----------------------------------------------------------------------
    def log_robot_meshes(self, variant: str, link_meshes: Mapping[str, Any], tinted: Sequence[str] = ()) -> None:
        """Static visual meshes of ``variant``'s links, ``robot/{variant}/links/{link}``.

        ``link_meshes``: link -> :class:`LinkMesh` or ``(vertices (V,3), faces (F,3), color)``,
        vertices in the LINK frame (see :func:`load_link_meshes`). The links ``tinted`` (the
        moving arm) take the variant's colour, half and half with their own, so overlapping
        variants can be told apart. Log the poses with :meth:`log_robot_trajectory`.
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
                if link in tinted:  # half the variant's colour, the mesh's own alpha
                    own = np.asarray(as_color(color), dtype=np.float64).reshape(-1)
                    mix = 0.5 * own[:3] + 0.5 * np.asarray(self.variant_color(variant)[:3], dtype=np.float64)
                    alpha = own[3] if len(own) > 3 else 255
                    color = np.array([*np.round(mix), alpha]).astype(np.uint8)
                kwargs["albedo_factor"] = color
            self._stream.log(
                entity_path("robot_link", variant=variant, link=link),
                rr.Mesh3D(
                    vertex_positions=mesh.vertices.astype(np.float32),
                    triangle_indices=mesh.faces.astype(np.uint32),
                    vertex_normals=normals.astype(np.float32),
                    **kwargs,
                ),
                static=True,
            )

    def log_robot_trajectory(
        self, variant: str, times: Any, link_transforms: Mapping[str, Any], timeline: str = MOTION_TIME
    ) -> None:
        """Link poses over time: ``link_transforms`` link -> ``T_world_link`` (T, 4, 4),
        ``times`` (T,) s on ``timeline`` (motion_time, or executable_time for the executable
        trajectory); one Transform3D per step at ``robot/{variant}/links/{link}``."""
        if not self._active():
            return
        variant = self._variant(variant)
        t = None
        for link, T_all in link_transforms.items():
            T = as_array(T_all, f"transforms of link '{link}'", (4, 4), ndim=3)
            if t is None:
                t = as_times(times, len(T))
                index = self._motion_index(t, timeline)
            elif len(T) != len(t):
                raise RecordingError(f"link '{link}' has {len(T)} transforms but times has {len(t)} entries.")
            if len(T) and bool((T == T[:1]).all()):  # a link that does not move: one static pose
                self._stream.log(
                    entity_path("robot_link", variant=variant, link=link),
                    rr.Transform3D(
                        translation=T[0, :3, 3].astype(np.float32),
                        quaternion=rr.Quaternion(xyzw=rotation_to_quaternion(T[0, :3, :3]).astype(np.float32)),
                    ),
                    static=True,
                )
                continue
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
            p0 = as_array([c[0] for c in items], f"capsule p0 of '{link}'", (3,), ndim=2)
            p1 = as_array([c[1] for c in items], f"capsule p1 of '{link}'", (3,), ndim=2)
            r = as_array([c[2] for c in items], f"capsule radius of '{link}'", (), ndim=1)
            lengths, trans, quats = capsules_from_segments(p0, p1)
            self._stream.log(
                entity_path("robot_link_capsules", variant=variant, link=link),
                rr.Capsules3D(
                    lengths=lengths,
                    radii=r,
                    translations=trans,
                    quaternions=quats,
                    colors=as_color(color),
                ),
                static=True,
            )

    def log_link_boxes(self, variant: str, boxes: Mapping[str, Sequence[tuple]], *, color: Any = None) -> None:
        """Collision boxes fixed to links (static): link -> list of ``(center (3,), half_size
        (3,), rotation (3, 3))`` in the LINK frame (m), drawn like the capsules."""
        if not self._active():
            return
        variant = self._variant(variant)
        color = color if color is not None else (*self.variant_color(variant)[:3], 90)
        for link, items in boxes.items():
            if not len(items):
                continue
            centers = as_array([b[0] for b in items], f"box centers of '{link}'", (3,), ndim=2)
            halves = as_array([b[1] for b in items], f"box half sizes of '{link}'", (3,), ndim=2)
            rotations = np.stack([np.asarray(b[2], dtype=np.float64) for b in items])
            self._stream.log(
                entity_path("robot_link_boxes", variant=variant, link=link),
                rr.Boxes3D(
                    centers=centers,
                    half_sizes=halves,
                    quaternions=rotation_to_quaternion(rotations).astype(np.float32),
                    colors=as_color(color),
                    fill_mode="solid",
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
        a = as_array(p0, "capsule p0", (-1, 3), ndim=3)
        b = as_array(p1, "capsule p1", (-1, 3), ndim=3)
        if a.shape != b.shape:
            raise RecordingError(f"capsule p0 {a.shape} and p1 {b.shape} differ in shape.")
        T, K = a.shape[:2]
        r = as_array(radii, "capsule radii", (), ndim=1)
        if len(r) != K:
            raise RecordingError(f"capsule radii has {len(r)} entries for {K} capsules.")
        t = as_times(times, T)
        path = entity_path("robot_capsules", variant=variant)
        static: dict[str, Any] = {"radii": r, "colors": as_color(color)}
        if labels is not None:
            static["labels"] = list(labels)
            static["show_labels"] = False
        self._stream.log(path, rr.Capsules3D.from_fields(**static), static=True)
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
        c = as_color(color)
        if boxes:
            centers = as_array([b[0] for b in boxes], "box centers", (3,), ndim=2)
            half = as_array([b[1] for b in boxes], "box half sizes", (3,), ndim=2)
            R = np.stack([np.eye(3) if len(b) < 3 or b[2] is None else np.asarray(b[2], float) for b in boxes])
            self._stream.log(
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
            centers = as_array([s[0] for s in spheres], "sphere centers", (3,), ndim=2)
            radii = as_array([s[1] for s in spheres], "sphere radii", (), ndim=1)
            self._stream.log(
                ENTITY_PATHS["obstacle_spheres"],
                rr.Points3D(centers, radii=radii, colors=c, labels=labels.get("spheres")),
                static=True,
            )
        if capsules:
            p0 = as_array([s[0] for s in capsules], "capsule p0", (3,), ndim=2)
            p1 = as_array([s[1] for s in capsules], "capsule p1", (3,), ndim=2)
            radii = as_array([s[2] for s in capsules], "capsule radii", (), ndim=1)
            lengths, trans, quats = capsules_from_segments(p0, p1)
            self._stream.log(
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
                entity_path("metric", variant=variant, name=name),
                values,
                times=times,
                name=f"{variant} {name.replace('_', ' ')}",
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
        variant = self._variant(variant)
        for joint, values in margins.items():
            self.log_scalars(
                entity_path("joint_margin", variant=variant, joint=joint),
                values,
                times=times,
                name=f"{variant} {joint}",
                color=self.variant_color(variant),
            )

    def log_timing(self, variant: str, times: Any, ratios: Mapping[str, Any]) -> None:
        """Per-step limit ratios of the executable trajectory, name -> (T,), over ``times``
        (T,) s on executable_time, at ``timing/{variant}/{name}``."""
        if not self._active():
            return
        variant = self._variant(variant)
        for name, values in ratios.items():
            self.log_scalars(
                entity_path("timing", variant=variant, name=name),
                values,
                times=times,
                name=f"{variant} {name.replace('_', ' ')}",
                color=self.variant_color(variant),
                timeline=EXECUTABLE_TIME,
            )

    def log_barriers(self, variant: str, times: Any, terms: Mapping[str, Any]) -> None:
        """Barrier/metric terms, term -> (T,) values, over ``times`` (T,) s."""
        if not self._active():
            return
        variant = self._variant(variant)
        for term, values in terms.items():
            self.log_scalars(
                entity_path("barrier", variant=variant, term=term),
                values,
                times=times,
                name=f"{variant} {term}",
                color=self.variant_color(variant),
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
        path = entity_path("solver_scalar", variant=variant, name=name)
        self.log_scalars(path, v, iterations=it, name=f"{variant} {name}", color=self.variant_color(variant))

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
        p = as_array(points, f"points of '{path}'", (3,), ndim=2)
        if labels is not None and len(labels) != len(p):
            raise RecordingError(f"'{path}' has {len(labels)} labels for {len(p)} points.")
        self._stream.log(
            path,
            rr.Points3D(
                p,
                colors=as_color(color),
                radii=radius,
                labels=None if labels is None else list(labels),
            ),
            static=True,
        )

    def _log_path(self, path, points, color, radius, what) -> None:
        if not self._active():
            return
        p = as_array(points, what, (3,), ndim=2)
        self._stream.log(path, rr.LineStrips3D([p], colors=as_color(color), radii=radius), static=True)


def _fmt(value: Any) -> str:
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if value is None:
        return "n/a"
    if isinstance(value, float | np.floating):
        v = float(value)
        return f"{v:.6g}" if np.isfinite(v) else str(v)  # as scores.json rounds: 1e-4 m of a distance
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
