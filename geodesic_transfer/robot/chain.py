"""Serial kinematic chain of one arm: exact, batched, twice-differentiable kinematics.

The chain runs from a base link to an end link of a URDF tree. Movable joints on that path
are the arm's degrees of freedom ``q`` (B, d); every other movable joint of the file is
frozen at a configured value. Each link of the tree is attached to an *anchor*: the last
arm joint on its path from the root (or the base, anchor -1), with a constant transform (the
constants are read from the URDF once, :mod:`geodesic_transfer.robot.chain_structure`).

Joint frame j after motion:  T_base_j(q) = T_base_{j-1}(q) T_fix_j Motion_j(q_j),
revolute Motion = Rot(axis, q) = I + sin(q) K + (1 - cos(q)) K^2 (Rodrigues, exact),
prismatic Motion = Trans(axis q). All maths is plain torch, so autograd gives exact first
and second derivatives (pytorch-kinematics' default backward returns zero Hessians).
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping

import torch

from geodesic_transfer.errors import ConfigurationError, RobotModelError
from geodesic_transfer.robot.chain_structure import chain_structure
from geodesic_transfer.robot.frames import JointFrames, LinkPoses, homogeneous
from geodesic_transfer.robot.kinematics_cache import forget_at_block_exit, in_shared_kinematics
from geodesic_transfer.robot.urdf import UrdfJoint, UrdfModel


class KinematicChain:
    """Arm of a URDF between ``base_link`` and ``end_link``.

    ``frozen_joints`` gives values for movable joints that are not arm joints (default 0,
    clipped to the joint's limits); ``limits`` overrides or supplies (lower, upper) per arm
    joint (required for ``continuous`` joints, which have none in the file).
    """

    branched = False  # serial: joint k moves every link anchored at k or beyond (see joint_mask)

    def __init__(
        self,
        urdf: UrdfModel,
        base_link: str,
        end_link: str,
        *,
        frozen_joints: Mapping[str, float] | None = None,
        limits: Mapping[str, tuple[float, float]] | None = None,
        name: str | None = None,
    ):
        s = chain_structure(urdf, base_link, end_link, frozen_joints=frozen_joints, limits=limits)
        self.urdf = urdf
        self.name = name or urdf.name
        self.base_link = base_link
        self.end_link = end_link
        self.joints: tuple[UrdfJoint, ...] = s.joints
        self.frozen_values = s.frozen_values
        self._lower, self._upper, self._velocity = s.lower, s.upper, s.velocity
        self.link_names, self.link_anchor = s.link_names, s.link_anchor
        self._T_link, self._anchor = s.T_link, s.anchor
        self._R_fix, self._RK, self._RKK, self._p_fix = s.R_fix, s.RK, s.RKK, s.p_fix
        self._axis, self._R_fix_axis, self._prismatic = s.axis, s.R_fix_axis, s.prismatic
        self._revolute = s.revolute
        self._frames_cache: tuple[torch.Tensor, int, JointFrames] | None = None
        # (weakref to the last tensor found finite, its version)
        self._finite_last: tuple[weakref.ref[torch.Tensor], int] | None = None
        self._link_index = {n: i for i, n in enumerate(self.link_names)}
        self._cache: dict[tuple, dict[str, torch.Tensor]] = {}

    # --- constants ------------------------------------------------------------------------
    def _constants(self, dtype: torch.dtype, device: torch.device) -> dict[str, torch.Tensor]:
        key = (dtype, device)
        if key not in self._cache:
            names = ("_T_link", "_R_fix", "_RK", "_RKK", "_p_fix", "_axis", "_R_fix_axis", "_prismatic")
            self._cache[key] = {n: getattr(self, n).to(dtype=dtype, device=device) for n in names}
        return self._cache[key]

    # --- public description ---------------------------------------------------------------
    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def joint_types(self) -> tuple[str, ...]:
        return tuple(j.type for j in self.joints)

    @property
    def lower(self) -> torch.Tensor:
        """Lower joint limits (d,), rad or m."""
        return self._lower.clone()

    @property
    def upper(self) -> torch.Tensor:
        """Upper joint limits (d,), rad or m."""
        return self._upper.clone()

    @property
    def velocity_limits(self) -> torch.Tensor:
        """URDF joint velocity limits (d,), rad/s or m/s (inf where the file gives none)."""
        return self._velocity.clone()

    def link_index(self, name: str) -> int:
        if name not in self._link_index:
            raise RobotModelError(f"unknown link '{name}' for {self.name}; links are: {', '.join(self.link_names)}")
        return self._link_index[name]

    def moving_links(self) -> tuple[str, ...]:
        """Links whose pose depends on the arm joints."""
        return tuple(n for n, a in zip(self.link_names, self.link_anchor, strict=True) if a >= 0)

    def __repr__(self) -> str:
        return f"KinematicChain({self.name!r}, base={self.base_link!r}, end={self.end_link!r}, dof={self.dof})"

    # --- validation ---------------------------------------------------------------------------
    def check_configuration(self, q: torch.Tensor, what: str = "q") -> torch.Tensor:
        """Validate ``q`` of shape (B, d) or (d,): floating dtype, finite. Returns (B, d)."""
        if not isinstance(q, torch.Tensor):
            raise ConfigurationError(f"{what} must be a torch.Tensor of shape (B, {self.dof}), got {type(q).__name__}.")
        if not q.is_floating_point():
            raise ConfigurationError(f"{what} has dtype {q.dtype}; use a floating dtype (torch.float64 recommended).")
        if q.shape[-1:] != (self.dof,) or q.dim() not in (1, 2):
            raise ConfigurationError(
                f"{what} has shape {tuple(q.shape)}; {self.name} expects (B, {self.dof}) or "
                f"({self.dof},) with joints {', '.join(self.joint_names)}."
            )
        # inside a shared_kinematics block (one metric evaluation, one guard pass) the terms
        # check the same tensor several times: the last tensor found finite there, unchanged
        # since (same object, same version), is not checked again; the memo ends with the block
        last = self._finite_last
        if last is None or last[0]() is not q or last[1] != q._version:
            if not bool(torch.isfinite(q).all()):
                bad = torch.nonzero(~torch.isfinite(q.reshape(-1, self.dof)))[0].tolist()
                raise ConfigurationError(
                    f"{what} contains NaN or inf (first at batch {bad[0]}, joint "
                    f"'{self.joint_names[bad[1]]}'); pass finite joint values."
                )
            if in_shared_kinematics():
                if self._finite_last is None:  # the first memo of this block: dropped at its end
                    forget_at_block_exit(self._forget_finite)
                self._finite_last = (weakref.ref(q), q._version)
        return q.reshape(-1, self.dof)

    def _forget_finite(self) -> None:
        self._finite_last = None

    # --- kinematics -------------------------------------------------------------------------
    def joint_frames(self, q: torch.Tensor) -> JointFrames:
        """Frames of the arm joints after motion, in the base frame.

        All local transforms T_fix_j Motion_j(q_j) are built at once, then chained with d
        matmuls of 4x4 matrices; joint axes follow as z_j = R_j a_j (a rotation about a_j
        leaves a_j fixed). Inside :func:`shared_kinematics` the result is memoised for the
        same input tensor, so the terms of a summed metric share one FK pass.
        """
        cached = self._frames_cache
        if cached is not None and cached[0] is q and cached[1] == q._version:
            return cached[2]
        q2 = self.check_configuration(q)
        c = self._constants(q2.dtype, q2.device)
        s, one_minus_c = torch.sin(q2)[..., None, None], (1.0 - torch.cos(q2))[..., None, None]
        R_local = c["_R_fix"] + s * c["_RK"] + one_minus_c * c["_RKK"]  # (B, d, 3, 3)
        p_local = c["_p_fix"] + q2[..., None] * c["_R_fix_axis"] * c["_prismatic"]  # (B, d, 3)
        # unbind and bmm: the same products as ``T @ T_local[:, j]``, without a select,
        # expand and reshape (and their backward nodes) per joint
        T_local = homogeneous(R_local, p_local).unbind(1)
        T = T_local[0]
        chained = [T]
        for j in range(1, self.dof):
            T = torch.bmm(T, T_local[j])
            chained.append(T)
        T_all = torch.stack(chained, 1)
        R, p = T_all[..., :3, :3], T_all[..., :3, 3]
        frames = JointFrames(R, p, (R @ c["_axis"][..., None])[..., 0])
        if forget_at_block_exit(self._forget_frames):
            self._frames_cache = (q, q._version, frames)
        return frames

    def _forget_frames(self) -> None:
        self._frames_cache = None

    def link_transforms(self, q: torch.Tensor, frames: JointFrames | None = None) -> torch.Tensor:
        """``T_base_link`` for all links, (B, L, 4, 4)."""
        q2 = self.check_configuration(q)
        frames = frames or self.joint_frames(q)
        c = self._constants(q2.dtype, q2.device)
        anchor = self._anchor.to(q2.device)
        idx = anchor.clamp(min=0)
        T_anchor = homogeneous(frames.rotation[:, idx], frames.origin[:, idx])
        T_moving = T_anchor @ c["_T_link"]
        T_static = c["_T_link"].expand_as(T_moving)
        return torch.where((anchor >= 0)[None, :, None, None], T_moving, T_static)

    def forward_kinematics(self, q: torch.Tensor) -> LinkPoses:
        """All link poses ``T_base_link`` as a mapping name -> (B, 4, 4) (or (4, 4) for q (d,))."""
        T = self.link_transforms(q)
        return LinkPoses(self.link_names, T if q.dim() == 2 else T[0])

    def link_pose(self, q: torch.Tensor, link: str | None = None) -> torch.Tensor:
        """``T_base_link`` (B, 4, 4) of one link (default: the end link)."""
        i = self.link_index(link or self.end_link)
        q2 = self.check_configuration(q)
        a = self.link_anchor[i]
        c = self._constants(q2.dtype, q2.device)
        if a < 0:
            T = c["_T_link"][i].expand(q2.shape[0], 4, 4)
        else:
            frames = self.joint_frames(q2)
            T = homogeneous(frames.rotation[:, a], frames.origin[:, a]) @ c["_T_link"][i]
        return T if q.dim() == 2 else T[0]

    def _points(self, frames: JointFrames, links: torch.Tensor, points: torch.Tensor, dtype, device):
        c = self._constants(dtype, device)
        anchor = self._anchor.to(device)[links]  # (P,)
        T_link = c["_T_link"][links]  # (P, 4, 4)
        local = torch.einsum("pij,...pj->...pi", T_link[:, :3, :3], points) + T_link[:, :3, 3]
        idx = anchor.clamp(min=0)
        R = frames.rotation[:, idx]  # (B, P, 3, 3)
        o = frames.origin[:, idx]
        moved = torch.einsum("bpij,bpj->bpi", R, local.expand(R.shape[0], -1, -1)) + o
        static = local.expand_as(moved)
        return torch.where((anchor >= 0)[None, :, None], moved, static), anchor

    def point_positions(self, q: torch.Tensor, links, points: torch.Tensor) -> torch.Tensor:
        """Base-frame positions (B, P, 3) of points fixed on links.

        ``links``: P link names or indices; ``points``: (P, 3) or (B, P, 3) in the link frames.
        """
        q2 = self.check_configuration(q)
        links = self._as_link_indices(links)
        frames = self.joint_frames(q)
        x, _ = self._points(frames, links, points.to(q2.dtype), q2.dtype, q2.device)
        return x

    def point_jacobians(
        self, q: torch.Tensor, links, points: torch.Tensor, frames: JointFrames | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Positions (B, P, 3) and positional Jacobians dx/dq (B, P, 3, d) of link-fixed points.

        Column k is ``z_k x (x - o_k)`` (revolute) or ``z_k`` (prismatic) for arm joints
        up to the point's anchor joint, 0 beyond it.
        """
        q2 = self.check_configuration(q)
        links = self._as_link_indices(links)
        frames = frames or self.joint_frames(q)
        x, anchor = self._points(frames, links, points.to(q2.dtype), q2.dtype, q2.device)
        return x, self._jacobian_at(frames, x, anchor)

    def jacobian_columns(self, frames: JointFrames) -> tuple[torch.Tensor, torch.Tensor]:
        """(Z, C), both (B, d, 3), such that column k of the positional Jacobian of a point x
        moved by joint k is ``z_k x x - C_k``: Z holds the revolute axes z_k (0 for prismatic
        joints), C_k = z_k x o_k (revolute) or -z_k (prismatic)."""
        z, o = frames.axis, frames.origin  # (B, d, 3)
        prismatic = self._constants(z.dtype, z.device)["_prismatic"]  # (d, 1), exact 0 / 1
        revolute = 1 - prismatic
        return z * revolute, torch.linalg.cross(z, o) * revolute - z * prismatic

    def joint_mask(self, anchor: torch.Tensor) -> torch.Tensor:
        """(P, d) bool: entry [p, k] says whether joint k moves a point anchored at joint frame
        ``anchor[p]`` (-1: the base, moved by no joint). Serial: k <= anchor[p]."""
        joints = torch.arange(self.dof, device=anchor.device)
        return joints[None, :] <= anchor[:, None]

    def _jacobian_at(self, frames: JointFrames, x: torch.Tensor, anchor: torch.Tensor):
        """Columns z_k x (x - o_k) = z_k x x - z_k x o_k (revolute) or z_k (prismatic), see
        :meth:`jacobian_columns`; zero beyond the point's anchor joint."""
        zr, C = self.jacobian_columns(frames)
        x0, x1, x2 = (x[..., i, None] for i in range(3))  # (B, P, 1)
        z0, z1, z2 = (zr[:, None, :, i] for i in range(3))  # (B, 1, d)
        J = torch.stack(
            [
                x2 * z1 - x1 * z2 - C[:, None, :, 0],
                x0 * z2 - x2 * z0 - C[:, None, :, 1],
                x1 * z0 - x0 * z1 - C[:, None, :, 2],
            ],
            -2,
        )  # (B, P, 3, d)
        return J * self.joint_mask(anchor).to(x)[None, :, None, :]

    def jacobian(self, q: torch.Tensor, link: str | None = None, point=None) -> torch.Tensor:
        """Geometric Jacobian (B, 6, d): rows 0-2 linear velocity of ``point`` (link frame,
        default the link origin), rows 3-5 angular velocity, both in the base frame."""
        q2 = self.check_configuration(q)
        i = self.link_index(link or self.end_link)
        point = torch.as_tensor([0.0, 0.0, 0.0] if point is None else point, dtype=q2.dtype, device=q2.device)
        frames = self.joint_frames(q2)
        _, Jv = self.point_jacobians(q2, [i], point[None], frames)
        revolute = torch.tensor(self._revolute, dtype=q2.dtype, device=q2.device)
        mask = self.joint_mask(torch.tensor([self.link_anchor[i]]))[0].to(q2.dtype)
        Jw = (frames.axis * (revolute * mask)[None, :, None]).transpose(1, 2)
        J = torch.cat([Jv[:, 0], Jw], dim=1)
        return J if q.dim() == 2 else J[0]

    def _as_link_indices(self, links) -> torch.Tensor:
        if isinstance(links, torch.Tensor):
            return links.long()
        return torch.tensor([self.link_index(n) if isinstance(n, str) else int(n) for n in links], dtype=torch.long)
