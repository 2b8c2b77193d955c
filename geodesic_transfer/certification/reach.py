"""How far a body can move when the arm's joints move: per-joint reach bounds.

A point p of a body on link L moves, when the arm joints move along q(t), with velocity

    p' = sum_k  q_k' * (axis_k x (p - o_k))     (revolute joint k, o_k a point on its axis)
              + q_k' * axis_k                    (prismatic joint k),

so over [u, v] the point travels at most  sum_k reach_k(L) * TV_k(u, v)  (TV: total
variation of the joint, :mod:`~geodesic_transfer.certification.curves`), with

    reach_k(L) >= max over configurations and points p of the body of |p - o_k|

for a revolute joint k that moves L (1 for a prismatic one, 0 for a joint that does not move L).
We bound |p - o_k| by the triangle inequality along the kinematic tree, independent of q:
o_k is the origin of joint k's frame; from there to L's frame origin the chain is the fixed
joint origins T_parent_joint of the joints between (their translations t_m) interleaved with
rotations, so that distance is <= sum_m |t_m|; a body point is then <= extent(L) = max |p_L|
from L's origin (p_L in L's frame: capsule end points + radius, box centre + half diagonal, or
the mesh vertices). The distance of two bodies changes by at most the sum of what their points
travel, so a distance d at time u is > d - (delta_A + delta_B) over [u, v] (static bodies and
obstacles: delta = 0).
"""

from __future__ import annotations

import numpy as np

from geodesic_transfer.collision.robot_geometry import BoxShape, CapsuleShape, body_parts


def shape_extent(shape) -> float:
    """max |p| (m) over the points p of a model body (link frame)."""
    out = 0.0
    for part in body_parts(shape):
        if isinstance(part, CapsuleShape):
            out = max(out, float(max(np.linalg.norm(part.a), np.linalg.norm(part.b))) + part.radius)
        elif isinstance(part, BoxShape):
            out = max(out, float(np.linalg.norm(part.center) + np.linalg.norm(part.half_size)))
        else:  # pragma: no cover - body_parts yields capsules and boxes only
            raise TypeError(f"unknown body part {type(part).__name__}")
    return out


def mesh_extent(parts) -> float:
    """max |p| (m) over the vertices of a link's meshes [(vertices (N, 3), faces), ...]."""
    return max((float(np.linalg.norm(v, axis=1).max()) for v, _ in parts if len(v)), default=0.0)


def link_reach(arm, link: str, extent: float) -> np.ndarray:
    """reach_k(link) (d,) for the arm joints k (m per rad; 1 for a prismatic joint)."""
    index = {name: k for k, name in enumerate(arm.joint_names)}
    out = np.zeros(arm.dof)
    travelled = 0.0  # sum of |t_m| from the link's frame up to the current joint's frame
    for joint in arm.urdf.path_to_root(link):
        k = index.get(joint.name)
        if k is not None:
            out[k] = 1.0 if joint.type == "prismatic" else travelled + extent
        travelled += float(np.linalg.norm(np.asarray(joint.T_parent_joint)[:3, 3]))
    return out


def pair_reach(arm, link_a: str, link_b: str | None, extents: dict[str, float]) -> np.ndarray:
    """reach_k(a) + reach_k(b) (d,): the bound on how fast the pair's distance can shrink per
    unit of |dq_k|; a static ``link_b`` (not moved by the arm, or None: an obstacle) adds 0."""
    moving = set(arm.moving_links())
    out = link_reach(arm, link_a, extents[link_a])
    if link_b is not None and link_b in moving:
        out = out + link_reach(arm, link_b, extents[link_b])
    return out
