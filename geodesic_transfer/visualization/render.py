"""Headless "screenshot-like" PNGs of the robot with matplotlib (Agg).

All triangles of all links (and box obstacles, and a tiled floor) go into ONE
``Poly3DCollection`` so matplotlib's per-polygon painter's sort orders them correctly;
faces are Lambert-shaded with a light that sits above and to the side of the camera.
Capsules are drawn as wireframes, hand paths as lines on top.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from geodesic_transfer.errors import RecordingError
from geodesic_transfer.files import write_atomic
from geodesic_transfer.visualization.meshes import as_link_mesh, decimate_mesh

PATH_COLORS = ("#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#17becf")
OBSTACLE_RGBA = (0.62, 0.55, 0.45, 0.5)  # a neutral wood tone: hand paths stay readable on it


def _world_triangles(link_meshes, transforms, budget: int):
    """(F, 3, 3) world triangles and (F, 4) float RGBA of the links that have a transform."""
    meshes = {name: as_link_mesh(m, f"mesh of link '{name}'") for name, m in link_meshes.items()}
    names = [n for n in meshes if n in transforms]
    if not names:
        raise RecordingError(
            "no link has both a mesh and a transform; link_meshes has "
            f"{sorted(meshes)[:5]}..., link_transforms has {sorted(transforms)[:5]}..."
        )
    total = sum(meshes[n].num_faces for n in names)
    tris, colors = [], []
    for n in names:
        m = meshes[n]
        color = np.asarray(m.color)
        per_vertex = color if color.ndim == 2 else None
        v, f, pv = m.vertices, m.faces, per_vertex
        share = max(60, int(budget * m.num_faces / max(total, 1)))
        if len(f) > share:
            v, f, pv = decimate_mesh(v, f, share, per_vertex)
        T = np.asarray(transforms[n], dtype=np.float64)
        if T.shape != (4, 4):
            raise RecordingError(f"transform of link '{n}' must be (4, 4), got {T.shape}.")
        w = v @ T[:3, :3].T + T[:3, 3]
        tris.append(w[f])
        if pv is not None:
            c = pv[f].astype(np.float64).mean(axis=1) / 255.0
        else:
            c = np.tile(color.astype(np.float64) / 255.0, (len(f), 1))
        colors.append(c)
    return np.concatenate(tris), np.concatenate(colors)


def _box_triangles(center, half, R) -> np.ndarray:
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    p = (corners * np.asarray(half, float)) @ np.asarray(R, float).T + np.asarray(center, float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return np.array([[p[a], p[b], p[c]] for q in quads for a, b, c in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))])


def _capsule_lines(a, b, r, n: int = 16) -> list[np.ndarray]:
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    length = np.linalg.norm(d)
    axis = d / length if length > 1e-9 else np.array([0.0, 0.0, 1.0])
    u = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(axis, u)
    t = np.linspace(0, 2 * np.pi, n + 1)
    ring = np.cos(t)[:, None] * u + np.sin(t)[:, None] * w
    lines = [a + r * ring, b + r * ring, 0.5 * (a + b) + r * ring]
    s = np.linspace(0, np.pi / 2, n // 2 + 1)
    for e in (u, w, -u, -w):
        side = np.vstack([a + r * e, b + r * e])
        cap_b = b + r * (np.cos(s)[:, None] * e + np.sin(s)[:, None] * axis)
        cap_a = a + r * (np.cos(s)[:, None] * e - np.sin(s)[:, None] * axis)
        lines += [side, cap_b, cap_a]
    return lines


def _shade(tris: np.ndarray, colors: np.ndarray, light: np.ndarray) -> np.ndarray:
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)
    lam = np.abs(n @ light)  # two-sided: decimated meshes have no reliable winding
    k = (0.42 + 0.58 * lam)[:, None]
    out = colors.copy()
    out[:, :3] = np.clip(colors[:, :3] * k + 0.06 * lam[:, None] ** 8, 0, 1)  # + soft highlight
    return out


def _view_vectors(elev: float, azim: float):
    e, a = np.radians(elev), np.radians(azim)
    to_camera = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    light = to_camera + 0.6 * np.array([0, 0, 1.0]) - 0.5 * right
    return to_camera, light / np.linalg.norm(light)


def _floor(lo, hi, z, tiles: int = 8):
    cx, cy = (lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2
    half = 0.5 * max(hi[0] - lo[0], hi[1] - lo[1]) * 1.15
    edges = np.linspace(-half, half, tiles + 1)
    tris, colors = [], []
    for i in range(tiles):
        for j in range(tiles):
            x0, x1 = cx + edges[i], cx + edges[i + 1]
            y0, y1 = cy + edges[j], cy + edges[j + 1]
            q = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])
            tris += [q[[0, 1, 2]], q[[0, 2, 3]]]
            g = 0.93 if (i + j) % 2 else 0.86
            colors += [(g, g, g, 1.0)] * 2
    return np.array(tris), np.array(colors)


def render_robot_png(
    path: str | os.PathLike,
    link_meshes: Mapping[str, Any],
    link_transforms: Mapping[str, Any] | Sequence[Mapping[str, Any]],
    *,
    capsules: Mapping[str, Sequence[tuple]] | None = None,
    hand_paths: Mapping[str, Any] | None = None,
    path_colors: Mapping[str, Any] | None = None,
    obstacles: Mapping[str, Sequence[tuple]] | None = None,
    view: tuple[float, float] = (15.0, 30.0),
    title: str | None = None,
    panel_titles: Sequence[str] | None = None,
    size: tuple[int, int] = (1200, 900),
    dpi: int = 100,
    max_faces: int = 30000,
    floor: bool = True,
    background: str = "white",
) -> Path:
    """Render the robot to a PNG of exactly ``size`` pixels; returns the path.

    Args:
        link_meshes: link -> LinkMesh or ``(vertices (V,3), faces (F,3), color)`` in the LINK
            frame (:func:`~geodesic_transfer.visualization.meshes.load_link_meshes`).
        link_transforms: link -> ``T_world_link`` (4, 4); a sequence of such dicts draws one
            panel per configuration, side by side.
        capsules: link -> ``[(p0 (3,), p1 (3,), radius), ...]`` in the link frame (wireframes).
        hand_paths: label -> (T, 3) world points, drawn as lines with a legend.
        path_colors: label -> matplotlib colour of a hand path (default: a fixed cycle).
        obstacles: ``{"boxes": [(center, half_size, R or None)], "spheres": [(center, r)],
            "capsules": [(p0, p1, r)]}`` in the world frame.
        view: (elevation, azimuth) in degrees of the camera.
        max_faces: triangle budget per panel (the meshes are decimated to it).
    """
    # Figure + FigureCanvasAgg directly: headless, and pyplot's global backend is untouched.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    configs = [link_transforms] if isinstance(link_transforms, Mapping) else list(link_transforms)
    if not configs:
        raise RecordingError("render_robot_png needs at least one set of link transforms.")
    hand_paths = {k: np.asarray(v, float).reshape(-1, 3) for k, v in (hand_paths or {}).items()}
    obstacles = obstacles or {}
    fig = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi, facecolor=background)
    FigureCanvasAgg(fig)
    to_camera, light = _view_vectors(*view)
    panels = []
    for transforms in configs:
        tris, colors = _world_triangles(link_meshes, transforms, max_faces)
        obstacle_tris, obstacle_colors = [], []
        for box in obstacles.get("boxes", ()):
            R = np.eye(3) if len(box) < 3 or box[2] is None else box[2]
            t = _box_triangles(box[0], box[1], R)
            obstacle_tris.append(t)
            obstacle_colors.append(np.tile(OBSTACLE_RGBA, (len(t), 1)))
        pts = [tris.reshape(-1, 3)] + [p for p in hand_paths.values()]
        pts += [t.reshape(-1, 3) for t in obstacle_tris]
        allp = np.concatenate(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        panels.append((tris, colors, obstacle_tris, obstacle_colors, lo, hi, transforms))
    # common bounds so the panels share one scale
    lo = np.min([p[4] for p in panels], axis=0)
    hi = np.max([p[5] for p in panels], axis=0)
    center = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo).max() * 1.02
    for k, (tris, colors, obstacle_tris, obstacle_colors, _, _, transforms) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1, projection="3d", computed_zorder=False)
        ax.set_facecolor(background)
        all_tris, all_colors = [tris], [colors]
        if floor:
            ft, fc = _floor(center - half, center + half, lo[2] - 0.002)
            all_tris.insert(0, ft)
            all_colors.insert(0, fc)
        all_tris += obstacle_tris
        all_colors += obstacle_colors
        T = np.concatenate(all_tris)
        C = _shade(np.concatenate(all_tris), np.concatenate(all_colors), light)
        if floor:  # the floor is not shaded
            C[: len(all_tris[0])] = all_colors[0]
        ax.add_collection3d(
            Poly3DCollection(T, facecolors=C, edgecolors=C, linewidths=0.15, antialiased=False, zorder=1)
        )
        for s in obstacles.get("spheres", ()):
            u, v = np.mgrid[0 : 2 * np.pi : 24j, 0 : np.pi : 12j]
            c, r = np.asarray(s[0], float), float(s[1])
            ax.plot_wireframe(
                c[0] + r * np.cos(u) * np.sin(v),
                c[1] + r * np.sin(u) * np.sin(v),
                c[2] + r * np.cos(v),
                color=OBSTACLE_RGBA[:3] + (0.7,),
                linewidth=0.6,
                zorder=2,
            )
        lines = []
        for link, items in (capsules or {}).items():
            if link not in transforms:
                continue
            Tl = np.asarray(transforms[link], float)
            for a, b, r in items:
                wa = Tl[:3, :3] @ np.asarray(a, float) + Tl[:3, 3]
                wb = Tl[:3, :3] @ np.asarray(b, float) + Tl[:3, 3]
                lines += _capsule_lines(wa, wb, float(r))
        for a, b, r in obstacles.get("capsules", ()):
            lines += _capsule_lines(a, b, float(r))
        if lines:
            ax.add_collection3d(Line3DCollection(lines, colors=[(1.0, 0.55, 0.0, 0.75)], linewidths=0.7, zorder=2))
        for i, (label, p) in enumerate(hand_paths.items()):
            color = (path_colors or {}).get(label, PATH_COLORS[i % len(PATH_COLORS)])
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color=color, linewidth=2.2, label=label, zorder=3)
            ax.scatter(*p[0], color=color, s=22, marker="o", zorder=4, depthshade=False)
            ax.scatter(*p[-1], color=color, s=30, marker="s", zorder=4, depthshade=False)
        ax.set_xlim(center[0] - half, center[0] + half)
        ax.set_ylim(center[1] - half, center[1] + half)
        ax.set_zlim(center[2] - half, center[2] + half)
        ax.set_box_aspect((1, 1, 1), zoom=1.4)
        ax.view_init(elev=view[0], azim=view[1])
        ax.set_proj_type("persp", focal_length=0.35)
        ax.set_axis_off()
        if panel_titles is not None and k < len(panel_titles):
            ax.set_title(panel_titles[k], fontsize=12, pad=-6)
        if hand_paths and k == len(panels) - 1:
            ax.legend(loc="lower right", fontsize=9, frameon=False)
    if title:
        fig.suptitle(title, fontsize=14, y=0.97)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.94 if title else 1, wspace=0)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, facecolor=background)
    return write_atomic(path, buffer.getvalue())
