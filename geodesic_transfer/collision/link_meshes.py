"""The collision geometry of a robot's links as triangles in the link frame: the ground truth of
:mod:`~geodesic_transfer.collision.mesh_check` and of the fitted collision model.

Meshes are read as they are; the URDF primitives (sphere, cylinder, box) are tessellated
(:func:`primitive_triangles`): a box exactly, a sphere and a cylinder as polyhedra through
points of their surfaces (inside the true shape by at most ``r (1 - cos(pi / sections))``),
or, with ``enclosing=True``, as polyhedra that enclose the true shape (what the fitter uses,
so that a fitted capsule encloses the primitive itself). A link without collision geometry
is represented by its visual meshes where ``visual`` asks for them (a robot entry's
``collision_from_visual``, e.g. the G1's rubber hands, which have visual meshes only).

trimesh is imported when a mesh is read: it is only needed where meshes are checked.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np

#: polygon sides of a tessellated cylinder and icosphere subdivisions of a sphere
CYLINDER_SECTIONS = 32
SPHERE_SUBDIVISIONS = 2


def primitive_triangles(kind: str, size, *, enclosing: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (N, 3), faces (F, 3)) of a URDF primitive centred at its own origin (a
    cylinder along z); ``enclosing``: a polyhedron that contains the primitive."""
    import trimesh

    if kind == "box":
        mesh = trimesh.creation.box(extents=[float(s) for s in size])
        return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)
    if kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=1.0)
        v = np.asarray(mesh.vertices, dtype=np.float64)
        f = np.asarray(mesh.faces, dtype=np.int64)
        grow = 1.0
        if enclosing:  # scale so that every face plane lies at distance >= 1 from the centre
            normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
            normals /= np.linalg.norm(normals, axis=1, keepdims=True)
            grow = 1.0 / float(np.abs(np.einsum("ij,ij->i", normals, v[f[:, 0]])).min())
        return v * float(size[0]) * grow, f
    if kind == "cylinder":
        radius, length = float(size[0]), float(size[1])
        if enclosing:  # a polygon whose edges touch the circle from outside
            radius /= math.cos(math.pi / CYLINDER_SECTIONS)
        mesh = trimesh.creation.cylinder(radius=radius, height=length, sections=CYLINDER_SECTIONS)
        return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)
    raise ValueError(f"unknown primitive '{kind}'; primitives are box, cylinder, sphere")


def geometry_triangles(geom, *, enclosing: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (N, 3) in the link frame, faces (F, 3)) of one URDF geometry element."""
    import trimesh

    if geom.kind == "mesh":
        mesh = cast("trimesh.Trimesh", trimesh.load(str(geom.filename), force="mesh", process=False))  # force="mesh"
        v = np.asarray(mesh.vertices, dtype=np.float64) * np.asarray(geom.scale, dtype=np.float64)
        f = np.asarray(mesh.faces, dtype=np.int64)
    else:
        v, f = primitive_triangles(geom.kind, geom.size, enclosing=enclosing)
    T = np.asarray(geom.T_link_geom, dtype=np.float64)
    return v @ T[:3, :3].T + T[:3, 3], f


def link_geometries(urdf, link: str, visual: bool = False) -> tuple:
    """The geometry elements that stand for ``link``: its collision elements, or its visual
    ones where it has none and ``visual`` is set."""
    element = urdf.links[link]
    if element.collisions or not visual:
        return element.collisions
    return element.visuals


def link_mesh_triangles(urdf, link: str, visual: bool = True) -> list[tuple[np.ndarray, np.ndarray]]:
    """(vertices (N, 3) in the link frame, faces (F, 3)) of each collision element of ``link``
    (meshes and tessellated primitives; the visual meshes of a link without collision
    geometry, unless ``visual=False``)."""
    return [geometry_triangles(g) for g in link_geometries(urdf, link, visual)]
