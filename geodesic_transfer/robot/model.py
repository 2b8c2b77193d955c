"""A robot arm: kinematic chain plus its kinetic-energy metric M(q), and its two frames.

Kinematics (``forward_kinematics``, ``link_pose``, ``joint_frames``) is in the arm's *base*
frame (its chain's first link, ``torso`` for ARMAR-6). Obstacles, recordings and the human
motion use the robot's *world* frame: the URDF root link (``world`` for ARMAR-6: z up, the
robot facing +x, its platform on z = 0). The two differ by the static transform
``T_base_world`` (the pose of the root link in the base frame; it depends only on the
joints outside the arm, frozen when the arm is loaded):

    x_world = T_world_base x_base,   T_world_link = T_world_base T_base_link,
    T_world_base = T_base_world^-1.

:meth:`RobotArm.to_world` and :meth:`RobotArm.from_world` apply them to points (..., 3) and
to poses (..., 4, 4).
"""

from __future__ import annotations

from collections.abc import Mapping

import torch

from geodesic_transfer.errors import ConfigurationError
from geodesic_transfer.robot.chain import KinematicChain
from geodesic_transfer.robot.dynamics import MassMatrix
from geodesic_transfer.robot.frames import JointFrames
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
        self._T_base_world: torch.Tensor | None = None

    @property
    def T_base_world(self) -> torch.Tensor:
        """The world frame (URDF root link) in the base frame, (4, 4) float64 (a copy)."""
        if self._T_base_world is None:
            q0 = torch.zeros(1, self.dof, dtype=torch.float64)
            self._T_base_world = self.link_transforms(q0)[0, self.link_index(self.urdf.root_link)].detach()
        return self._T_base_world.clone()

    @property
    def T_world_base(self) -> torch.Tensor:
        """The base frame in the world frame, (4, 4) float64: T_base_world^-1."""
        return torch.linalg.inv(self.T_base_world)

    def to_world(self, x: torch.Tensor) -> torch.Tensor:
        """Base-frame points (..., 3) or poses ``T_base_*`` (..., 4, 4) in the world frame
        (``T_world_base x``), in x's dtype and device; e.g. ``arm.to_world(arm.link_pose(q))``."""
        return _transform(self.T_world_base, x, "to_world")

    def from_world(self, x: torch.Tensor) -> torch.Tensor:
        """World-frame points (..., 3) or poses ``T_world_*`` (..., 4, 4) in the base frame
        (``T_base_world x``), in x's dtype and device."""
        return _transform(self.T_base_world, x, "from_world")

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


def _transform(T: torch.Tensor, x: torch.Tensor, name: str) -> torch.Tensor:
    """T (4, 4) applied to points x (..., 3) (R x + p) or to poses x (..., 4, 4) (T x)."""
    if not torch.is_tensor(x) or not x.is_floating_point():
        raise ConfigurationError(
            f"{name} takes a floating-point tensor of points (..., 3) or poses (..., 4, 4), got "
            f"{type(x).__name__ if not torch.is_tensor(x) else x.dtype}; e.g. torch.tensor([0.7, 0.0, 0.8], "
            "dtype=torch.float64)."
        )
    T = T.to(dtype=x.dtype, device=x.device)
    if x.shape[-2:] == (4, 4):
        return T @ x
    if x.shape[-1:] == (3,):
        return x @ T[:3, :3].T + T[:3, 3]
    raise ConfigurationError(f"{name} takes points (..., 3) or poses (..., 4, 4); got shape {tuple(x.shape)}.")
