"""Figures of a run (matplotlib, Agg): joint trajectories with limits (paper Fig. 6) and hand
paths in task space with the obstacles (Figs. 7a, 8a)."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from geodesic_transfer.collision.obstacles import BoxObstacle, obstacle_from_config  # noqa: E402
from geodesic_transfer.evaluation.style import variant_style  # noqa: E402
from geodesic_transfer.files import write_atomic  # noqa: E402


def _save(fig, path: Path, tight: bool = True) -> None:
    """The figure as a PNG at ``path``, written atomically (``tight``: cropped to its content,
    at the cost of a second render)."""
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight" if tight else None)
    finally:
        plt.close(fig)
    write_atomic(path, buffer.getvalue())


def plot_joint_trajectories(
    path: Path,
    joint_names,
    lower,
    upper,
    trajectories: dict,
    title: str = "",
    assumed=(),
    units=(),
    velocities: dict | None = None,
    velocity_limits=None,
) -> None:
    """One panel per joint: q_i(t) of every variant (``{name: (times (T,), q (T, d))}``) and the
    joint limits as black lines, dotted for the joints whose limits are ``assumed`` (d,) bool
    (not in the robot file: ARMAR-6's continuous joints); ``units`` (d,) per joint (default
    rad). With ``velocities`` (``{(name, executable): (times, qd)}``, executable a bool: drawn
    dotted, on its own timeline) each joint gets a velocity panel beside it, with
    +-``velocity_limits`` (d,) as grey lines."""
    d = len(joint_names)
    assumed = list(assumed) or [False] * d
    units = list(units) or ["rad"] * d
    cols = 2
    rows = (d + 1) // cols if velocities is None else d
    fig, axes = plt.subplots(rows, cols, figsize=(10, (2.0 if velocities is None else 1.5) * rows), sharex="col")
    axes = np.atleast_1d(axes).ravel()
    position_axes = axes if velocities is None else axes[0::2]
    styles = {name: variant_style(name, list(trajectories)) for name in trajectories}
    limit_handles: dict[str, object] = {}
    for j in range(d):
        ax = position_axes[j]
        for name, (t, q) in trajectories.items():
            ax.plot(t, q[:, j], linewidth=1.4, **styles[name])
        label = "assumed joint limit (none in the robot file)" if assumed[j] else "joint limit"
        for limit in (lower[j], upper[j]):
            line = ax.axhline(float(limit), color="black", linewidth=1.0, linestyle=":" if assumed[j] else "-")
        limit_handles.setdefault(label, line)
        ax.set_ylabel(f"{joint_names[j].replace('_joint', '')} [{units[j]}]", fontsize=8)
        ax.tick_params(labelsize=7)
        if velocities is not None:
            _velocity_panel(axes[2 * j + 1], j, velocities, velocity_limits, units[j], limit_handles)
    for ax in axes[d if velocities is None else 2 * d :]:
        ax.axis("off")
    for ax in axes[-cols:]:
        ax.set_xlabel("time [s]")
    if velocities is not None:
        axes[-1].set_xlabel("time [s] (dotted: executable timing)")
    handles, labels = position_axes[0].get_legend_handles_labels()
    handles += list(limit_handles.values())
    labels += list(limit_handles)
    # fixed margins in inches (title and legend above, time labels below): one render only
    height = fig.get_figheight()
    fig.subplots_adjust(left=0.08, right=0.99, bottom=0.5 / height, top=1 - 0.75 / height, hspace=0.3, wspace=0.22)
    fig.legend(
        handles,
        labels,
        loc="upper center",
        bbox_to_anchor=(0.5, 1 - 0.3 / height),
        ncol=len(labels),
        fontsize=8,
        frameon=False,
    )
    fig.suptitle(title, y=1 - 0.05 / height)
    _save(fig, path, tight=False)


def _velocity_panel(ax, j: int, velocities: dict, limits, unit: str, limit_handles: dict) -> None:
    names = list(dict.fromkeys(n for n, _ in velocities))
    for (name, executable), (t, qd) in velocities.items():
        style = dict(variant_style(name, names))
        style.pop("label", None)
        if executable:
            style["linestyle"] = ":"
        ax.plot(t, qd[:, j], linewidth=1.6 if executable else 1.1, **style)
    if limits is not None and np.isfinite(limits[j]):
        for sign in (-1, 1):
            line = ax.axhline(sign * float(limits[j]), color="0.45", linewidth=1.6, linestyle="-")
        limit_handles.setdefault("velocity limit", line)
    ax.set_ylabel(f"qd [{unit}/s]", fontsize=8)
    ax.tick_params(labelsize=7)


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


def _stadium(a2: np.ndarray, b2: np.ndarray, radius: float) -> np.ndarray:
    """Outline (H, 2) of a capsule's projection: the 2-D segment a2-b2 swept by a disc."""
    angles = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    circle = radius * np.stack([np.cos(angles), np.sin(angles)], -1)
    return _convex_hull(np.concatenate([a2 + circle, b2 + circle]))


def _tube(a: np.ndarray, b: np.ndarray, radius: float, n: int = 16):
    """Surface grid (X, Y, Z) of a capsule's cylinder from a to b (3-D wireframe)."""
    axis = b - a
    length = np.linalg.norm(axis)
    u = axis / length if length > 0 else np.array([0.0, 0.0, 1.0])
    e1 = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    phi, t = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0.0, 1.0, 4))
    grid = a + t[..., None] * axis + radius * (np.cos(phi)[..., None] * e1 + np.sin(phi)[..., None] * e2)
    return grid[..., 0], grid[..., 1], grid[..., 2]


def plot_hand_paths(
    path: Path, hand_paths: dict, obstacles=(), reference=None, keyposes=None, title: str = "", held_arm=None
) -> None:
    """Hand paths ``{name: (T, 3)}`` (world frame, m) in 3-D and three orthographic views
    (side x-z, front y-z, top x-y), with obstacles (config dicts) drawn to scale, the scaled
    human hand path as reference and, where the scene holds the other arm, ``held_arm``
    ``(label, (P, 3) link origins from shoulder to hand)``. All four panels have equal
    scales on their axes (metres are not distorted)."""
    fig = plt.figure(figsize=(12, 10))
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    views = (  # (axes, horizontal and vertical coordinate, name, labels)
        (fig.add_subplot(2, 2, 2), (0, 2), "side view", ("x (forward) [m]", "z (up) [m]")),
        (fig.add_subplot(2, 2, 3), (1, 2), "front view (from ahead of the robot)", ("y (left) [m]", "z (up) [m]")),
        (fig.add_subplot(2, 2, 4), (0, 1), "top view", ("x (forward) [m]", "y (left) [m]")),
    )
    extent, reach = [], []  # drawn path points and obstacle points, for the 3-D panel's scale

    def draw(points: np.ndarray, **style) -> None:
        ax3.plot(points[:, 0], points[:, 1], points[:, 2], **style)
        style.pop("label", None)
        for ax, (i, j), _, _ in views:
            ax.plot(points[:, i], points[:, j], **style)
        extent.append(points)

    if reference is not None:
        draw(np.asarray(reference), color="gray", linewidth=1.0, label="human (scaled)")
    for name, xyz in hand_paths.items():
        style = variant_style(name, list(hand_paths))
        draw(np.asarray(xyz), linewidth=1.6, **style)
    if keyposes is not None:
        k = np.asarray(keyposes)
        ax3.scatter(k[:, 0], k[:, 1], k[:, 2], color="black", s=12, label="key poses")
        for ax, (i, j), _, _ in views:
            ax.scatter(k[:, i], k[:, j], color="black", s=12)
        extent.append(k)
    if held_arm is not None:
        label, links = held_arm
        links = np.asarray(links)
        draw(links, color="0.25", linewidth=2.5, marker="o", markersize=3, label=label)
    for ob in obstacles:
        if ob["type"] == "box":
            box = obstacle_from_config(ob)  # its rotation from rpy or rotation
            assert isinstance(box, BoxObstacle)
            for a, b in box_edges(box.center, box.size, box.rotation):
                ax3.plot(*np.stack([a, b]).T, color="black", linewidth=0.8)
            corners = box_corners(box.center, box.size, box.rotation)
            for ax, (i, j), _, _ in views:  # the box's outline in the view: the hull of its corners
                ax.add_patch(plt.Polygon(_convex_hull(corners[:, [i, j]]), closed=True, color="0.6", alpha=0.6))
            reach.append(corners)
        elif ob["type"] == "sphere":
            c, r = np.asarray(ob["center"], dtype=float), float(ob["radius"])
            u, v = np.mgrid[0 : 2 * np.pi : 16j, 0 : np.pi : 8j]
            ax3.plot_wireframe(
                c[0] + r * np.cos(u) * np.sin(v),
                c[1] + r * np.sin(u) * np.sin(v),
                c[2] + r * np.cos(v),
                color="0.5",
                linewidth=0.4,
            )
            for ax, (i, j), _, _ in views:
                ax.add_patch(plt.Circle((c[i], c[j]), r, color="0.6", alpha=0.6))
            reach.append(np.stack([c - r, c + r]))
        elif ob["type"] == "capsule":
            a, b, r = np.asarray(ob["a"], dtype=float), np.asarray(ob["b"], dtype=float), float(ob["radius"])
            ax3.plot_wireframe(*_tube(a, b, r), color="0.5", linewidth=0.4)
            for ax, (i, j), _, _ in views:  # its projection: a stadium of the capsule's radius
                ax.add_patch(plt.Polygon(_stadium(a[[i, j]], b[[i, j]], r), closed=True, color="0.6", alpha=0.6))
            reach.append(np.stack([np.minimum(a, b) - r, np.maximum(a, b) + r]))
    _equal_scale_3d(ax3, extent, reach)
    ax3.set_xlabel("x [m]", labelpad=10)
    ax3.set_ylabel("y [m]", labelpad=10)
    ax3.set_zlabel("z [m]", labelpad=10)
    ax3.legend(fontsize=7, loc="upper left")
    for ax, _, name, (xlabel, ylabel) in views:
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(name, fontsize=9)
    fig.suptitle(
        f"{title}\nhand point paths (collisions are scored on every link's capsules, not on this point;"
        "\na path beside an obstacle can cross it in one projection: compare the views)",
        fontsize=11,
    )
    fig.tight_layout()
    _save(fig, path)


def _equal_scale_3d(ax, paths: list, obstacles: list, around: float = 0.5) -> None:
    """Limits of equal length on the three axes and a cubic box (one metre is as long along
    x, y and z) around the finite points of ``paths`` ((n, 3) arrays), widened to the
    obstacles' points ``obstacles`` up to ``around`` m beyond them (a far obstacle does not
    shrink the paths to a dot)."""
    finite = lambda arrays: [a[np.isfinite(a).all(-1)] for a in arrays if len(a)]  # noqa: E731
    core = np.concatenate(finite(paths) or [np.zeros((0, 3))])
    near = np.concatenate(finite(obstacles) or [np.zeros((0, 3))])
    if len(core) == 0:
        core = near if len(near) else np.zeros((1, 3))
    lo, hi = core.min(0), core.max(0)
    if len(near):
        near = np.clip(near, lo - around, hi + around)
        lo, hi = np.minimum(lo, near.min(0)), np.maximum(hi, near.max(0))
    half = max(float((hi - lo).max()) / 2, 1e-3) * 1.05
    mid = (lo + hi) / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1), zoom=0.85)
