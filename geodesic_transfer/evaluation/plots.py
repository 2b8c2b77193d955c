"""Figures of a run (matplotlib, Agg): joint trajectories with limits (paper Fig. 6) and hand
paths in task space with the obstacles (Figs. 7a, 8a)."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from geodesic_transfer.collision.obstacles import obstacle_from_config  # noqa: E402
from geodesic_transfer.evaluation.style import variant_style  # noqa: E402
from geodesic_transfer.files import write_atomic  # noqa: E402


def _save(fig, path: Path) -> None:
    """The figure as a PNG at ``path``, written atomically."""
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    finally:
        plt.close(fig)
    write_atomic(path, buffer.getvalue())


def plot_joint_trajectories(path: Path, joint_names, lower, upper, trajectories: dict, title: str = "") -> None:
    """One panel per joint: q_i(t) of every variant (``{name: (times (T,), q (T, d))}``) and the
    joint limits as black lines."""
    d = len(joint_names)
    cols = 2
    rows = (d + 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(10, 2.0 * rows), sharex=True)
    axes = np.atleast_1d(axes).ravel()
    styles = {name: variant_style(name, list(trajectories)) for name in trajectories}
    for j in range(d):
        ax = axes[j]
        for name, (t, q) in trajectories.items():
            ax.plot(t, q[:, j], linewidth=1.4, **styles[name])
        for limit in (lower[j], upper[j]):
            ax.axhline(float(limit), color="black", linewidth=1.0)
        ax.set_ylabel(joint_names[j].replace("_joint", ""), fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes[d:]:
        ax.axis("off")
    for ax in axes[-cols:]:
        ax.set_xlabel("time [s]")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.legend(
        handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.965), ncol=len(labels), fontsize=8, frameon=False
    )
    fig.suptitle(title, y=0.995)
    _save(fig, path)


_CUBE = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
_CUBE_EDGES = [(0, 1), (0, 2), (0, 4), (1, 3), (1, 5), (2, 3), (2, 6), (3, 7), (4, 5), (4, 6), (5, 7), (6, 7)]


def box_corners(center, size, R=None) -> np.ndarray:
    """The 8 corners (8, 3) of a box with full edge lengths ``size`` and axes ``R``."""
    corners = _CUBE * (np.asarray(size) / 2)
    return corners @ (np.eye(3) if R is None else np.asarray(R)).T + np.asarray(center)


def box_edges(center, size, R=None) -> list:
    """Its 12 edges as (start, end) corner pairs."""
    corners = box_corners(center, size, R)
    return [(corners[a], corners[b]) for a, b in _CUBE_EDGES]


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (H, 2) of 2-D points with a positive area (a box's
    projected corners)."""
    from scipy.spatial import ConvexHull

    points = np.asarray(points, dtype=float)
    return points[ConvexHull(points).vertices]


def plot_hand_paths(path: Path, hand_paths: dict, obstacles=(), reference=None, keyposes=None, title: str = "") -> None:
    """Hand paths ``{name: (T, 3)}`` (world frame, m) in 3-D, side view (x-z) and top view
    (x-y), with obstacles (config dicts) and the scaled human hand path as reference."""
    fig = plt.figure(figsize=(15, 4.8))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    views = (
        (fig.add_subplot(1, 3, 2), 2, "side view", "z (up) [m]"),
        (fig.add_subplot(1, 3, 3), 1, "top view", "y (left) [m]"),
    )
    if reference is not None:
        ax3.plot(*np.asarray(reference).T, color="gray", linewidth=1.0, label="human (scaled)")
        for ax, j, _, _ in views:
            ax.plot(reference[:, 0], reference[:, j], color="gray", linewidth=1.0)
    for name, xyz in hand_paths.items():
        xyz = np.asarray(xyz)
        style = variant_style(name, list(hand_paths))
        ax3.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], linewidth=1.6, **style)
        for ax, j, _, _ in views:
            ax.plot(xyz[:, 0], xyz[:, j], linewidth=1.6, color=style["color"], linestyle=style["linestyle"])
    if keyposes is not None:
        k = np.asarray(keyposes)
        ax3.scatter(k[:, 0], k[:, 1], k[:, 2], color="black", s=12, label="key poses")
        for ax, j, _, _ in views:
            ax.scatter(k[:, 0], k[:, j], color="black", s=12)
    for ob in obstacles:
        if ob["type"] == "box":
            box = obstacle_from_config(ob)  # its rotation from rpy or rotation
            for a, b in box_edges(box.center, box.size, box.rotation):
                ax3.plot(*np.stack([a, b]).T, color="black", linewidth=0.8)
            corners = box_corners(box.center, box.size, box.rotation)
            for ax, j, _, _ in views:  # the box's outline in the view: the hull of its corners
                outline = _convex_hull(corners[:, [0, j]])
                ax.add_patch(plt.Polygon(outline, closed=True, color="0.6", alpha=0.6))
        elif ob["type"] == "sphere":
            c = np.asarray(ob["center"])
            u, v = np.mgrid[0 : 2 * np.pi : 16j, 0 : np.pi : 8j]
            r = ob["radius"]
            ax3.plot_wireframe(
                c[0] + r * np.cos(u) * np.sin(v),
                c[1] + r * np.sin(u) * np.sin(v),
                c[2] + r * np.cos(v),
                color="0.5",
                linewidth=0.4,
            )
            for ax, j, _, _ in views:
                ax.add_patch(plt.Circle((c[0], c[j]), r, color="0.6", alpha=0.6))
        elif ob["type"] == "capsule":
            a, b = np.asarray(ob["a"]), np.asarray(ob["b"])
            ax3.plot(*np.stack([a, b]).T, color="0.5", linewidth=4)
            for ax, j, _, _ in views:
                ax.plot([a[0], b[0]], [a[j], b[j]], color="0.6", linewidth=6, alpha=0.6)
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_box_aspect(None, zoom=0.8)  # room for the axis labels beside the tick labels
    ax3.zaxis.labelpad = 6
    ax3.legend(fontsize=7, loc="upper left")
    for ax, _, name, label in views:
        ax.set_xlabel("x (forward) [m]")
        ax.set_ylabel(label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(name, fontsize=9)
    fig.suptitle(title)
    _save(fig, path)
