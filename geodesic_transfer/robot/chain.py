"""Serial kinematic chain of one arm: exact, batched, twice-differentiable kinematics.

The chain runs from a base link to an end link of a URDF tree. Movable joints on that path
are the arm's degrees of freedom ``q`` (B, d); every other movable joint of the file is
frozen at a configured value. Each link of the tree is attached to an *anchor*: the last
arm joint on its path from the root (or the base, anchor -1), with a constant transform.

Joint frame j after motion:  T_base_j(q) = T_base_{j-1}(q) T_fix_j Motion_j(q_j),
revolute Motion = Rot(axis, q) = I + sin(q) K + (1 - cos(q)) K^2 (Rodrigues, exact),
prismatic Motion = Trans(axis q). All maths is plain torch, so autograd gives exact first
and second derivatives (pytorch-kinematics' default backward returns zero Hessians).
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import torch

from geodesic_transfer.errors import ConfigurationError, RobotModelError
from geodesic_transfer.robot.kinematics_cache import forget_at_block_exit, in_shared_kinematics
from geodesic_transfer.robot.urdf import MOVABLE_TYPES, UrdfJoint, UrdfModel


@dataclass(frozen=True)
class JointFrames:
    """Arm joint frames in the base frame: rotations (B, d, 3, 3), origins (B, d, 3), axes (B, d, 3)."""

    rotation: torch.Tensor
    origin: torch.Tensor
    axis: torch.Tensor


class LinkPoses(Mapping):
    """Poses ``T_base_link`` of all links, (B, 4, 4) each; ``stacked`` is (B, L, 4, 4)."""

    def __init__(self, names: tuple[str, ...], stacked: torch.Tensor):
        self.names = names
        self.stacked = stacked
        self._index = {n: i for i, n in enumerate(names)}

    def __getitem__(self, name: str) -> torch.Tensor:
        if name not in self._index:
            raise RobotModelError(f"unknown link '{name}'; links are: {', '.join(self.names)}")
        return self.stacked[..., self._index[name], :, :]

    def __iter__(self):
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)


def transform_points(T: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """Points x (..., 3) mapped by the homogeneous transform T (4, 4): R x + p."""
    return x @ T[:3, :3].T + T[:3, 3]


def homogeneous(R: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
    """Stack rotation (..., 3, 3) and translation (..., 3) into (..., 4, 4), autograd-safe."""
    top = torch.cat([R, p[..., None]], dim=-1)
    bottom = torch.zeros_like(top[..., :1, :])
    bottom[..., 0, 3] = 1.0
    return torch.cat([top, bottom], dim=-2)


def _T_inverse(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _joint_motion(joint: UrdfJoint, value: float) -> np.ndarray:
    T = np.eye(4)
    if joint.type in ("revolute", "continuous"):
        K = _skew(joint.axis)
        T[:3, :3] = np.eye(3) + np.sin(value) * K + (1 - np.cos(value)) * K @ K
    elif joint.type == "prismatic":
        T[:3, 3] = joint.axis * value
    return T


class KinematicChain:
    """Arm of a URDF between ``base_link`` and ``end_link``.

    ``frozen_joints`` gives values for movable joints that are not arm joints (default 0,
    clipped to the joint's limits); ``limits`` overrides or supplies (lower, upper) per arm
    joint (required for ``continuous`` joints, which have none in the file).
    """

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
        for role, link in (("base_link", base_link), ("end_link", end_link)):
            if link not in urdf.links:
                raise RobotModelError(
                    f"{role} '{link}' is not a link of {urdf.source}; links are: {', '.join(urdf.links)}"
                )
        self.urdf = urdf
        self.name = name or urdf.name
        self.base_link = base_link
        self.end_link = end_link
        frozen_joints = dict(frozen_joints or {})
        limits = dict(limits or {})

        chain_path = urdf.path_between(base_link, end_link)
        if chain_path is None:
            raise RobotModelError(
                f"end_link '{end_link}' is not a descendant of base_link '{base_link}' in "
                f"{urdf.source}; choose an end link below the base."
            )
        self.joints: tuple[UrdfJoint, ...] = tuple(j for j in chain_path if j.type in MOVABLE_TYPES)
        if not self.joints:
            raise RobotModelError(f"no movable joint between '{base_link}' and '{end_link}'.")
        arm_names = {j.name for j in self.joints}
        for joint_name in frozen_joints:
            if joint_name not in urdf.joints:
                raise RobotModelError(
                    f"frozen joint '{joint_name}' is not a joint of {urdf.source}; joints are: {', '.join(urdf.joints)}"
                )
            if joint_name in arm_names:
                raise RobotModelError(f"joint '{joint_name}' is an arm joint; it cannot be frozen.")
            if urdf.joints[joint_name].type not in MOVABLE_TYPES:
                raise RobotModelError(
                    f"frozen joint '{joint_name}' is a {urdf.joints[joint_name].type} joint; only movable "
                    "joints take a value."
                )
        for joint_name in limits:
            if joint_name not in arm_names:
                raise RobotModelError(
                    f"limits given for '{joint_name}', which is not an arm joint; arm joints "
                    f"are: {', '.join(j.name for j in self.joints)}",
                    argument="limits",
                )
        self.frozen_values = {
            j.name: self._frozen_value(j, frozen_joints.get(j.name))
            for j in urdf.joints.values()
            if j.type in MOVABLE_TYPES and j.name not in arm_names
        }
        lower, upper = [], []
        for joint in self.joints:
            given = limits.get(joint.name, (joint.lower, joint.upper))
            try:
                lo, hi = (None if v is None else float(v) for v in given)
            except (TypeError, ValueError):
                raise RobotModelError(
                    f"limits['{joint.name}'] = {given!r}: give two numbers (lower, upper), e.g. "
                    f"limits={{'{joint.name}': (-1.0, 1.0)}}.",
                    argument="limits",
                ) from None
            if lo is None or hi is None:
                raise RobotModelError(
                    f"joint '{joint.name}' is '{joint.type}' and has no limits in the file; "
                    f"give them with limits={{'{joint.name}': (lower, upper)}}.",
                    argument="limits",
                )
            if not lo < hi:
                raise RobotModelError(
                    f"joint '{joint.name}': lower limit {lo} >= upper {hi}.",
                    argument="limits" if joint.name in limits else None,
                )
            lower.append(lo)
            upper.append(hi)
        self._lower = torch.tensor(lower, dtype=torch.float64)
        self._upper = torch.tensor(upper, dtype=torch.float64)
        self._velocity = torch.tensor(
            [j.velocity if j.velocity else float("inf") for j in self.joints], dtype=torch.float64
        )
        self._build_tables()

    # --- construction -------------------------------------------------------------------
    @staticmethod
    def _frozen_value(joint: UrdfJoint, value: float | None) -> float:
        lo = joint.lower if joint.lower is not None else -np.inf
        hi = joint.upper if joint.upper is not None else np.inf
        if value is None:
            return float(np.clip(0.0, lo, hi))
        if not lo - 1e-12 <= value <= hi + 1e-12:
            raise RobotModelError(f"frozen joint '{joint.name}' = {value} is outside its limits [{lo}, {hi}].")
        return float(value)

    def _build_tables(self) -> None:
        urdf = self.urdf
        arm_index = {j.name: i for i, j in enumerate(self.joints)}
        # Static pose of every link in the root frame at q = 0 of the arm joints.
        T_root: dict[str, np.ndarray] = {urdf.root_link: np.eye(4)}
        anchor: dict[str, int] = {urdf.root_link: -1}
        T_anchor: dict[str, np.ndarray] = {}  # link pose in its anchor joint frame
        order = self._topological_joints()
        for joint in order:
            value = self.frozen_values.get(joint.name, 0.0)
            T_root[joint.child] = T_root[joint.parent] @ joint.T_parent_joint @ _joint_motion(joint, value)
            if joint.name in arm_index:
                anchor[joint.child] = arm_index[joint.name]
                T_anchor[joint.child] = np.eye(4)
            else:
                anchor[joint.child] = anchor[joint.parent]
                if anchor[joint.parent] >= 0:
                    T_anchor[joint.child] = T_anchor[joint.parent] @ joint.T_parent_joint @ _joint_motion(joint, value)
        T_base_root = _T_inverse(T_root[self.base_link])
        # Fixed transform into each arm joint frame from the previous arm joint's frame.
        fix_list = []
        prev_T = T_root[self.base_link]
        for joint in self.joints:
            T_joint_origin = T_root[joint.parent] @ joint.T_parent_joint
            fix_list.append(_T_inverse(prev_T) @ T_joint_origin)
            prev_T = T_joint_origin  # the joint frame at q_j = 0
        self.link_names = tuple(n for n in urdf.links)
        self.link_anchor = tuple(anchor[n] for n in self.link_names)
        static = []
        for n in self.link_names:
            static.append(T_anchor[n] if anchor[n] >= 0 else T_base_root @ T_root[n])
        dt = torch.float64
        self._T_link = torch.tensor(np.stack(static), dtype=dt)  # (L, 4, 4)
        self._anchor = torch.tensor(self.link_anchor, dtype=torch.long)
        fix = np.stack(fix_list)
        axes = np.stack([j.axis for j in self.joints])
        K = np.stack([_skew(a) for a in axes])
        R_fix = fix[:, :3, :3]
        self._R_fix = torch.tensor(R_fix, dtype=dt)
        self._RK = torch.tensor(R_fix @ K, dtype=dt)
        self._RKK = torch.tensor(R_fix @ K @ K, dtype=dt)
        self._p_fix = torch.tensor(fix[:, :3, 3], dtype=dt)
        self._axis = torch.tensor(axes, dtype=dt)
        self._R_fix_axis = torch.tensor(np.einsum("jab,jb->ja", R_fix, axes), dtype=dt)
        self._revolute = tuple(j.type in ("revolute", "continuous") for j in self.joints)
        self._prismatic = torch.tensor([[0.0 if r else 1.0] for r in self._revolute], dtype=dt)
        revolute_mask = torch.tensor(self._revolute, dtype=dt)[:, None, None]
        self._RK = self._RK * revolute_mask
        self._RKK = self._RKK * revolute_mask
        self._frames_cache: tuple[torch.Tensor, int, JointFrames] | None = None
        # (weakref to the last tensor found finite, its version)
        self._finite_last: tuple[weakref.ref[torch.Tensor], int] | None = None
        self._link_index = {n: i for i, n in enumerate(self.link_names)}
        self._cache: dict[tuple, dict[str, torch.Tensor]] = {}

    def _topological_joints(self) -> list[UrdfJoint]:
        by_parent: dict[str, list[UrdfJoint]] = {}
        for joint in self.urdf.joints.values():
            by_parent.setdefault(joint.parent, []).append(joint)
        order, stack = [], [self.urdf.root_link]
        while stack:
            link = stack.pop()
            for joint in by_parent.get(link, []):
                order.append(joint)
                stack.append(joint.child)
        return order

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
        joints = torch.arange(self.dof, device=x.device)
        mask = (joints[None, :] <= anchor[:, None]).to(x.dtype)  # (P, d)
        return J * mask[None, :, None, :]

    def jacobian(self, q: torch.Tensor, link: str | None = None, point=None) -> torch.Tensor:
        """Geometric Jacobian (B, 6, d): rows 0-2 linear velocity of ``point`` (link frame,
        default the link origin), rows 3-5 angular velocity, both in the base frame."""
        q2 = self.check_configuration(q)
        i = self.link_index(link or self.end_link)
        point = torch.as_tensor([0.0, 0.0, 0.0] if point is None else point, dtype=q2.dtype, device=q2.device)
        frames = self.joint_frames(q2)
        _, Jv = self.point_jacobians(q2, [i], point[None], frames)
        revolute = torch.tensor(self._revolute, dtype=q2.dtype, device=q2.device)
        mask = (torch.arange(self.dof) <= self.link_anchor[i]).to(q2.dtype)
        Jw = (frames.axis * (revolute * mask)[None, :, None]).transpose(1, 2)
        J = torch.cat([Jv[:, 0], Jw], dim=1)
        return J if q.dim() == 2 else J[0]

    def _as_link_indices(self, links) -> torch.Tensor:
        if isinstance(links, torch.Tensor):
            return links.long()
        return torch.tensor([self.link_index(n) if isinstance(n, str) else int(n) for n in links], dtype=torch.long)
