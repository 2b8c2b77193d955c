"""The collision meshes of a robot's links as triangles in the link frame: the ground truth of
:mod:`~geodesic_transfer.collision.mesh_check` and of the fitted collision model.

trimesh is imported when a mesh is read: it is only needed where meshes are checked.
"""

from __future__ import annotations

from typing import cast

import numpy as np


def link_mesh_triangles(urdf, link: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(vertices (N, 3) in the link frame, faces (F, 3)) of each collision mesh of ``link``."""
    import trimesh

    out = []
    for geom in urdf.links[link].collisions:
        if geom.kind != "mesh":
            continue
        mesh = cast("trimesh.Trimesh", trimesh.load(str(geom.filename), force="mesh", process=False))  # force="mesh"
        v = np.asarray(mesh.vertices, dtype=np.float64) * np.asarray(geom.scale, dtype=np.float64)
        T = np.asarray(geom.T_link_geom, dtype=np.float64)
        out.append((v @ T[:3, :3].T + T[:3, 3], np.asarray(mesh.faces, dtype=np.int64)))
    return out
