"""The arm's moving capsules, posed from its joint frames in the region-major layout of
:mod:`~geodesic_transfer.collision.kernels`."""

from __future__ import annotations

import numpy as np
import torch

from geodesic_transfer.collision.robot_geometry import CapsuleShape
from geodesic_transfer.errors import CollisionModelError
from geodesic_transfer.robot.frames import homogeneous

F64 = torch.float64


class ArmCapsules:
    """Capsules of some moving links of an arm, posed from the arm's joint frames.

    Each capsule's end points are stored in its link's *anchor* joint frame (the last arm
    joint moving the link), so ``x = R_anchor(q) p + o_anchor(q)`` is one batched product
    over the needed anchor frames only.
    """

    def __init__(self, arm, model, links):
        self.arm = arm
        self.links = tuple(links)
        q0 = torch.zeros(1, arm.dof, dtype=F64)
        frames = arm.joint_frames(q0)
        T0 = arm.link_transforms(q0, frames)[0]
        anchors, ends, T_al, radii = [], [], [], []
        for link in self.links:
            i = arm.link_index(link)
            anchor = arm.link_anchor[i]
            if anchor < 0:
                raise CollisionModelError(f"link '{link}' does not move with {arm.name}.")
            body = model.body(link)
            if not isinstance(body, CapsuleShape):
                raise CollisionModelError(
                    f"link '{link}' moves with {arm.name} but its body is a {body.kind}; "
                    f"moving links must be capsules (bodies.{link}.type)."
                )
            T_anchor = homogeneous(frames.rotation[0, anchor], frames.origin[0, anchor])
            T = torch.linalg.solve(T_anchor, T0[i])  # link pose in the anchor frame
            pts = torch.as_tensor(np.stack([body.a, body.b]), dtype=F64)
            ends.append(pts @ T[:3, :3].T + T[:3, 3])
            T_al.append(T)
            anchors.append(anchor)
            radii.append(body.radius)
        self.anchor = torch.tensor(anchors, dtype=torch.long)
        self.ends = torch.stack(ends)  # (K, 2, 3) in the anchor frames
        T_al = torch.stack(T_al)
        self.R_al, self.p_al = T_al[:, :3, :3], T_al[:, :3, 3]  # link in anchor frame
        self.radius = torch.tensor(radii, dtype=F64)  # (K,)
        self.len2 = (self.ends[:, 1] - self.ends[:, 0]).pow(2).sum(-1)  # (K,) constant
        if bool((self.len2 <= 1e-20).any()):  # the kernels divide by it
            bad = [n for n, v in zip(self.links, self.len2.tolist(), strict=True) if v <= 1e-20]
            raise CollisionModelError(f"the capsule(s) of {', '.join(bad)} have zero length; give a > 1e-10 m segment.")

    def pose(self, frames, link_frames: bool = True) -> dict[str, torch.Tensor]:
        """Region-major capsule geometry: end point ``A`` and axis ``D`` (3, K, B) in the base
        frame and, with ``link_frames`` (what :meth:`to_link` needs), link rotations ``R``
        (3, 3, K, B) and origins ``o`` (3, K, B)."""
        anchor = self.anchor.to(frames.rotation.device)
        R = frames.rotation[:, anchor]  # (B, K, 3, 3)
        o = frames.origin[:, anchor]  # (B, K, 3)
        X = torch.einsum("bkij,knj->bkni", R, self.ends.to(R)) + o[:, :, None, :]
        pose = {
            "A": X[:, :, 0].permute(2, 1, 0).contiguous(),
            "D": (X[:, :, 1] - X[:, :, 0]).permute(2, 1, 0).contiguous(),
        }
        if link_frames:
            pose["R"] = (R @ self.R_al.to(R)).permute(2, 3, 1, 0).contiguous()
            pose["o"] = (torch.einsum("bkij,kj->bki", R, self.p_al.to(R)) + o).permute(2, 1, 0).contiguous()
        return pose

    @staticmethod
    def to_link(pose, k: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """Base-frame points x (3, R, B) on the links of capsules k (R,) -> link frames."""
        k = k.to(x.device)
        R = pose["R"].index_select(2, k)  # (3, 3, R, B)
        w = x - pose["o"].index_select(1, k)
        return (R * w[:, None]).sum(0)  # R^T w
