"""A robot arm: kinematic chain plus its kinetic-energy metric M(q)."""

from __future__ import annotations

from collections.abc import Mapping

import torch

from geodesic_transfer.robot.chain import JointFrames, KinematicChain
from geodesic_transfer.robot.dynamics import MassMatrix
from geodesic_transfer.robot.urdf import UrdfModel


class RobotArm(KinematicChain):
    """One arm of a robot: exact float64 kinematics and the joint-space mass matrix.

    ``robot`` and ``arm`` name it (e.g. "armar6", "right"); ``shoulder_link`` is the link
    whose origin serves as the arm's shoulder for retargeting.
    """

    def __init__(
        self,
        urdf: UrdfModel,
        base_link: str,
        end_link: str,
        *,
        robot: str,
        arm: str,
        shoulder_link: str | None = None,
        frozen_joints: Mapping[str, float] | None = None,
        limits: Mapping[str, tuple[float, float]] | None = None,
    ):
        super().__init__(
            urdf,
            base_link,
            end_link,
            frozen_joints=frozen_joints,
            limits=limits,
            name=f"{robot}/{arm}",
        )
        self.robot = robot
        self.arm = arm
        self.shoulder_link = shoulder_link or self.joints[0].child
        self._mass_matrix = MassMatrix(self)

    def mass_matrix(self, q: torch.Tensor, frames: JointFrames | None = None) -> torch.Tensor:
        """M(q): (B, d) -> (B, d, d) (or (d,) -> (d, d)), kg m^2, symmetric positive definite."""
        return self._mass_matrix(q, frames)

    def kinetic_energy(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """T = 1/2 qd^T M(q) qd, (B,) J."""
        M = self.mass_matrix(q)
        return 0.5 * torch.einsum("...i,...ij,...j->...", qd, M, qd)

    def arm_length(self, link: str | None = None) -> float:
        """Stretched length (m) from ``link``'s origin (default the shoulder link) to the end
        link: the sum of the joint-to-joint offsets beyond the joint nearest to that origin."""
        q0 = torch.zeros(1, self.dof, dtype=torch.float64)
        frames = self.joint_frames(q0)
        points = torch.cat([frames.origin[0], self.link_pose(q0, self.end_link)[0, None, :3, 3]])
        start = self.link_pose(q0, link or self.shoulder_link)[0, :3, 3]
        i0 = int(torch.argmin(torch.linalg.norm(points - start, dim=-1)))
        return float(torch.linalg.norm(points[i0 + 1 :] - points[i0:-1], dim=-1).sum())
