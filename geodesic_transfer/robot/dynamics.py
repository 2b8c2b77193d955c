"""Joint-space mass matrix M(q) of a kinematic chain: the kinetic-energy metric.

All links rigidly attached to arm joint j's frame are merged once into one composite body
(mass m_j, CoM c_j, inertia I_j about c_j, in joint frame j). Then

    M(q) = sum_j  m_j Jv_j^T Jv_j + Jw_j^T (R_j I_j R_j^T) Jw_j,

with Jv_j the positional Jacobian of c_j and Jw_j the angular Jacobian of frame j
(columns z_k for revolute joints k <= j). The result equals pinocchio's CRBA.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from geodesic_transfer.robot.chain import KinematicChain
from geodesic_transfer.robot.frames import JointFrames


@dataclass(frozen=True)
class CompositeBodies:
    """One rigid body per arm joint frame: mass (d,), CoM (d, 3), inertia about CoM (d, 3, 3)."""

    mass: torch.Tensor
    com: torch.Tensor
    inertia: torch.Tensor


def composite_bodies(chain: KinematicChain) -> CompositeBodies:
    """Merge link inertials per anchor frame (parallel-axis theorem)."""
    d = chain.dof
    mass = np.zeros(d)
    first = np.zeros((d, 3))
    second = np.zeros((d, 3, 3))  # sum of I_i + m_i (|c|^2 I - c c^T) about the frame origin
    T_link = chain._T_link.numpy()
    for name, anchor in zip(chain.link_names, chain.link_anchor, strict=True):
        inertial = chain.urdf.links[name].inertial
        if anchor < 0 or inertial is None or inertial.mass == 0.0 and not inertial.inertia.any():
            continue
        R, p = T_link[chain.link_index(name), :3, :3], T_link[chain.link_index(name), :3, 3]
        c = R @ inertial.com + p
        I = R @ inertial.inertia @ R.T
        mass[anchor] += inertial.mass
        first[anchor] += inertial.mass * c
        second[anchor] += I + inertial.mass * (c @ c * np.eye(3) - np.outer(c, c))
    com = np.where(mass[:, None] > 0, first / np.maximum(mass, 1e-300)[:, None], 0.0)
    inertia = second - mass[:, None, None] * (
        np.einsum("j,jab->jab", np.einsum("ja,ja->j", com, com), np.broadcast_to(np.eye(3), (d, 3, 3)))
        - np.einsum("ja,jb->jab", com, com)
    )
    dt = torch.float64
    return CompositeBodies(torch.tensor(mass, dtype=dt), torch.tensor(com, dtype=dt), torch.tensor(inertia, dtype=dt))


class MassMatrix:
    """Callable ``q (B, d) -> M(q) (B, d, d)`` for a chain, constants cached per dtype/device."""

    def __init__(self, chain: KinematicChain):
        self.chain = chain
        self.bodies = composite_bodies(chain)
        self._cache: dict = {}

    def _constants(self, dtype, device):
        key = (dtype, device)
        if key not in self._cache:
            b = self.bodies
            revolute = torch.tensor(self.chain._revolute, dtype=dtype, device=device)
            lower = torch.tril(torch.ones(self.chain.dof, self.chain.dof, dtype=dtype, device=device))
            self._cache[key] = (
                b.mass.to(dtype=dtype, device=device),
                b.com.to(dtype=dtype, device=device),
                b.inertia.to(dtype=dtype, device=device),
                revolute,
                lower,  # lower[j, k] = 1 for k <= j: joint k moves body j
            )
        return self._cache[key]

    def __call__(self, q: torch.Tensor, frames: JointFrames | None = None) -> torch.Tensor:
        q2 = self.chain.check_configuration(q)
        frames = frames or self.chain.joint_frames(q)
        mass, com, inertia, revolute, lower = self._constants(q2.dtype, q2.device)
        R, o, z = frames.rotation, frames.origin, frames.axis  # (B,d,3,3), (B,d,3), (B,d,3)
        B, d = q2.shape
        # products as bmm over (B d) or B: the same as broadcasting @, with fewer autograd nodes
        # (R is reshaped once per use, so that its gradient sums the same terms in the same order)
        flat_R = lambda: R.reshape(B * d, 3, 3)  # noqa: E731
        c = torch.bmm(flat_R(), com.expand(B, d, 3).reshape(B * d, 3, 1)).reshape(B, d, 3) + o  # CoM of body j
        lever = c[:, :, None, :] - o[:, None, :, :]  # (B, j, k, 3)
        zk = z[:, None, :, :].expand_as(lever)
        Jv = torch.where(revolute[None, None, :, None] > 0, torch.linalg.cross(zk, lever), zk)
        Jv = Jv * (lower * mass.sqrt()[:, None])[None, :, :, None]
        Jw = zk * (lower[:, :, None] * revolute[None, :, None])[None]
        inertia_b = inertia.expand(B, d, 3, 3).reshape(B * d, 3, 3)
        Iw = torch.bmm(torch.bmm(flat_R(), inertia_b), flat_R().transpose(1, 2))  # (B d, 3, 3)
        IJw = torch.bmm(Jw.reshape(B * d, d, 3), Iw).reshape(B, d, d, 3)  # Iw symmetric
        # sum over bodies j and axes x as one (d x 3d) @ (3d x d) product per configuration
        flat = lambda T: T.permute(0, 2, 1, 3).reshape(B, d, 3 * d)  # noqa: E731
        Jv_flat, Jw_flat = flat(Jv), flat(Jw)
        M = torch.bmm(Jv_flat, Jv_flat.transpose(1, 2)) + torch.bmm(flat(IJw), Jw_flat.transpose(1, 2))
        M = 0.5 * (M + M.transpose(-1, -2))
        return M if q.dim() == 2 else M[0]
