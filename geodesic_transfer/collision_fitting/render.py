"""PNG renders of a fitted collision model: the collision meshes with the fitted capsules and
boxes and the obstacles, at given poses (``scripts/render_capsules.py``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from geodesic_transfer.collision.link_meshes import link_mesh_triangles
from geodesic_transfer.collision.obstacles import as_obstacles, base_from_world
from geodesic_transfer.collision.robot_geometry import CapsuleShape, body_parts
from geodesic_transfer.evaluation.plots import box_edges
from geodesic_transfer.robot.registry import load_robot


def _capsule_surface(a, b, r, n=14):
    """Points (m, k, 3) of a capsule's surface for plot_surface / plot_wireframe."""
    d = b - a
    L = float(np.linalg.norm(d))
    z = d / L if L > 1e-12 else np.array([0.0, 0.0, 1.0])
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    phi = np.linspace(0, 2 * np.pi, 2 * n)
    theta = np.linspace(-np.pi / 2, np.pi / 2, n)
    rows = []
    for th in theta:
        h = r * np.sin(th) + (L if th > 0 else 0.0)
        rho = r * np.cos(th)
        rows.append(a + np.outer(np.cos(phi), x) * rho + np.outer(np.sin(phi), y) * rho + h * z)
        if abs(th) < 1e-12:
            rows.append(rows[-1] + L * z)
    return np.stack(rows)


def render_poses(
    model,
    poses: dict,
    path,
    *,
    obstacles=(),
    robot: str = "armar6",
    views=((15, -60), (10, 20)),
    mesh_alpha: float = 0.25,
) -> list:
    """PNG per pose: the collision meshes (grey) with the fitted capsules/boxes (coloured
    wireframes) and obstacles (red), in the world frame, two views side by side.

    ``poses``: name -> {"right": q (d,), "left": q (d,)} (missing arms at 0). Returns the
    written paths.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    out_dir = Path(path)
    out_dir.mkdir(parents=True, exist_ok=True)
    arms = {side: load_robot(robot, side) for side in ("right", "left")}
    urdf = arms["right"].urdf
    T_wb = np.linalg.inv(base_from_world(arms["right"]).numpy())
    meshes = {link: link_mesh_triangles(urdf, link) for link in model.bodies}
    obstacles = as_obstacles(obstacles)
    written = []
    for name, pose in poses.items():
        T_link = {}
        for side, arm in arms.items():
            q = torch.as_tensor(pose.get(side, np.zeros(arm.dof)), dtype=torch.float64)
            T = arm.link_transforms(q[None])[0].numpy()
            for link in model.bodies:
                i = arm.link_index(link)
                if side == "right" or arm.link_anchor[i] >= 0:
                    T_link[link] = T_wb @ T[i]
        fig = plt.figure(figsize=(6 * len(views), 6))
        for v, (elev, azim) in enumerate(views):
            ax = fig.add_subplot(1, len(views), v + 1, projection="3d")
            for link, parts in meshes.items():
                T = T_link[link]
                for verts, faces in parts:
                    w = verts @ T[:3, :3].T + T[:3, 3]
                    ax.add_collection3d(
                        Poly3DCollection(w[faces], facecolor=(0.6, 0.6, 0.6), alpha=mesh_alpha, linewidths=0)
                    )
            for k, (link, body) in enumerate(model.bodies.items()):
                T = T_link[link]
                color = plt.cm.tab10(k % 10)
                for part in body_parts(body):
                    if isinstance(part, CapsuleShape):
                        a = T[:3, :3] @ part.a + T[:3, 3]
                        b = T[:3, :3] @ part.b + T[:3, 3]
                        S = _capsule_surface(a, b, part.radius)
                        ax.plot_wireframe(
                            S[..., 0], S[..., 1], S[..., 2], color=color, linewidth=0.4, rstride=2, cstride=3
                        )
                    else:
                        c = T[:3, :3] @ part.center + T[:3, 3]
                        ax.add_collection3d(
                            Line3DCollection(
                                box_edges(c, 2 * part.half_size, T[:3, :3] @ part.rotation),
                                colors=[color],
                                linewidths=1.0,
                            )
                        )
            for ob in obstacles:
                if ob.kind == "box":
                    ax.add_collection3d(
                        Line3DCollection(box_edges(ob.center, ob.size, ob.rotation), colors="red", linewidths=1.2)
                    )
                elif ob.kind == "sphere":
                    S = _capsule_surface(ob.center, ob.center, ob.radius)
                    ax.plot_wireframe(S[..., 0], S[..., 1], S[..., 2], color="red", linewidth=0.4)
                else:
                    S = _capsule_surface(ob.a, ob.b, ob.radius)
                    ax.plot_wireframe(S[..., 0], S[..., 1], S[..., 2], color="red", linewidth=0.4)
            ax.set_xlim(-0.8, 1.0)
            ax.set_ylim(-0.9, 0.9)
            ax.set_zlim(0.0, 1.8)
            ax.set_box_aspect((1.8, 1.8, 1.8))
            ax.view_init(elev=elev, azim=azim)
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            ax.set_zlabel("z (m)")
        fig.suptitle(f"{robot} collision model over meshes: {name} (world frame)")
        fig.tight_layout()
        file = out_dir / f"capsules_{name}.png"
        fig.savefig(file, dpi=110)
        plt.close(fig)
        written.append(file)
    return written
