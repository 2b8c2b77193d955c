"""The structure of one arm in a URDF tree: its joints, limits, frozen joints and constant tables.

:func:`chain_structure` reads the arm between a base link and an end link once, checks what
was asked for (links of the file, frozen joints that are movable and not arm joints, limits
for every arm joint) and precomputes, in float64, the constants that
:class:`~geodesic_transfer.robot.chain.KinematicChain` evaluates its kinematics with:

* per arm joint j, the fixed transform T_fix_j from the previous arm joint's frame (at q = 0)
  into joint j's frame, split as R_fix, R_fix K and R_fix K^2 (K the skew matrix of the
  joint axis; the last two zero for prismatic joints), p_fix and R_fix a;
* per link, its *anchor*: the last arm joint on its path from the root (or -1, the base), and
  its constant pose in that anchor joint's frame (or in the base frame, anchor -1). Every other
  movable joint of the file is frozen at its configured value (default 0, clipped to its
  limits) and folded into these constants.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import torch

from geodesic_transfer.errors import RobotModelError
from geodesic_transfer.robot.urdf import MOVABLE_TYPES, UrdfJoint, UrdfModel


@dataclass(frozen=True)
class ChainStructure:
    """An arm's joints and the constant tables of its kinematics (all float64, on the CPU).

    ``joints``: the arm joints, base to end; ``frozen_values``: the value of every other movable
    joint; ``lower``, ``upper``, ``velocity`` (d,): joint limits (inf where no velocity limit is
    given); ``link_names``, ``link_anchor``: every link of the file and its anchor joint (-1:
    the base); ``T_link`` (L, 4, 4): the link's pose in its anchor frame (or the base frame),
    ``anchor`` (L,) the anchors as a tensor; ``R_fix``, ``RK``, ``RKK`` (d, 3, 3), ``p_fix``,
    ``axis``, ``R_fix_axis`` (d, 3) and ``prismatic`` (d, 1, exact 0 / 1): the joints' fixed
    transforms and axes (module docstring); ``revolute``: per joint, revolute or continuous.
    """

    joints: tuple[UrdfJoint, ...]
    frozen_values: dict[str, float]
    lower: torch.Tensor
    upper: torch.Tensor
    velocity: torch.Tensor
    link_names: tuple[str, ...]
    link_anchor: tuple[int, ...]
    T_link: torch.Tensor
    anchor: torch.Tensor
    R_fix: torch.Tensor
    RK: torch.Tensor
    RKK: torch.Tensor
    p_fix: torch.Tensor
    axis: torch.Tensor
    R_fix_axis: torch.Tensor
    prismatic: torch.Tensor
    revolute: tuple[bool, ...]


def chain_structure(
    urdf: UrdfModel,
    base_link: str,
    end_link: str,
    *,
    frozen_joints: Mapping[str, float] | None = None,
    limits: Mapping[str, tuple[float, float]] | None = None,
) -> ChainStructure:
    """The arm of ``urdf`` between ``base_link`` and ``end_link``, checked (see
    :class:`~geodesic_transfer.robot.chain.KinematicChain` for the arguments)."""
    for role, link in (("base_link", base_link), ("end_link", end_link)):
        if link not in urdf.links:
            raise RobotModelError(f"{role} '{link}' is not a link of {urdf.source}; links are: {', '.join(urdf.links)}")
    frozen_joints = dict(frozen_joints or {})
    limits = dict(limits or {})

    chain_path = urdf.path_between(base_link, end_link)
    if chain_path is None:
        raise RobotModelError(
            f"end_link '{end_link}' is not a descendant of base_link '{base_link}' in "
            f"{urdf.source}; choose an end link below the base."
        )
    joints: tuple[UrdfJoint, ...] = tuple(j for j in chain_path if j.type in MOVABLE_TYPES)
    if not joints:
        raise RobotModelError(f"no movable joint between '{base_link}' and '{end_link}'.")
    arm_names = {j.name for j in joints}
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
                f"are: {', '.join(j.name for j in joints)}",
                argument="limits",
            )
    frozen_values = {
        j.name: _frozen_value(j, frozen_joints.get(j.name))
        for j in urdf.joints.values()
        if j.type in MOVABLE_TYPES and j.name not in arm_names
    }
    lower, upper = _joint_limits(joints, limits)
    velocity = torch.tensor([j.velocity if j.velocity else float("inf") for j in joints], dtype=torch.float64)
    return _tables(urdf, base_link, joints, frozen_values, lower, upper, velocity)


def _joint_limits(
    joints: tuple[UrdfJoint, ...], limits: Mapping[str, tuple[float, float]]
) -> tuple[torch.Tensor, torch.Tensor]:
    """(lower, upper) (d,) of the arm joints: ``limits`` where given, else the file's."""
    lower, upper = [], []
    for joint in joints:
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
    return torch.tensor(lower, dtype=torch.float64), torch.tensor(upper, dtype=torch.float64)


def _frozen_value(joint: UrdfJoint, value: float | None) -> float:
    lo = joint.lower if joint.lower is not None else -np.inf
    hi = joint.upper if joint.upper is not None else np.inf
    if value is None:
        return float(np.clip(0.0, lo, hi))
    if not lo - 1e-12 <= value <= hi + 1e-12:
        raise RobotModelError(f"frozen joint '{joint.name}' = {value} is outside its limits [{lo}, {hi}].")
    return float(value)


def _tables(
    urdf: UrdfModel,
    base_link: str,
    joints: tuple[UrdfJoint, ...],
    frozen_values: dict[str, float],
    lower: torch.Tensor,
    upper: torch.Tensor,
    velocity: torch.Tensor,
) -> ChainStructure:
    arm_index = {j.name: i for i, j in enumerate(joints)}
    # Static pose of every link in the root frame at q = 0 of the arm joints.
    T_root: dict[str, np.ndarray] = {urdf.root_link: np.eye(4)}
    anchor: dict[str, int] = {urdf.root_link: -1}
    T_anchor: dict[str, np.ndarray] = {}  # link pose in its anchor joint frame
    for joint in _topological_joints(urdf):
        value = frozen_values.get(joint.name, 0.0)
        T_root[joint.child] = T_root[joint.parent] @ joint.T_parent_joint @ _joint_motion(joint, value)
        if joint.name in arm_index:
            anchor[joint.child] = arm_index[joint.name]
            T_anchor[joint.child] = np.eye(4)
        else:
            anchor[joint.child] = anchor[joint.parent]
            if anchor[joint.parent] >= 0:
                T_anchor[joint.child] = T_anchor[joint.parent] @ joint.T_parent_joint @ _joint_motion(joint, value)
    T_base_root = _T_inverse(T_root[base_link])
    # Fixed transform into each arm joint frame from the previous arm joint's frame.
    fix_list = []
    prev_T = T_root[base_link]
    for joint in joints:
        T_joint_origin = T_root[joint.parent] @ joint.T_parent_joint
        fix_list.append(_T_inverse(prev_T) @ T_joint_origin)
        prev_T = T_joint_origin  # the joint frame at q_j = 0
    link_names = tuple(n for n in urdf.links)
    link_anchor = tuple(anchor[n] for n in link_names)
    static = []
    for n in link_names:
        static.append(T_anchor[n] if anchor[n] >= 0 else T_base_root @ T_root[n])
    dt = torch.float64
    fix = np.stack(fix_list)
    axes = np.stack([j.axis for j in joints])
    K = np.stack([_skew(a) for a in axes])
    R_fix = fix[:, :3, :3]
    revolute = tuple(j.type in ("revolute", "continuous") for j in joints)
    revolute_mask = torch.tensor(revolute, dtype=dt)[:, None, None]
    return ChainStructure(
        joints=joints,
        frozen_values=frozen_values,
        lower=lower,
        upper=upper,
        velocity=velocity,
        link_names=link_names,
        link_anchor=link_anchor,
        T_link=torch.tensor(np.stack(static), dtype=dt),  # (L, 4, 4)
        anchor=torch.tensor(link_anchor, dtype=torch.long),
        R_fix=torch.tensor(R_fix, dtype=dt),
        RK=torch.tensor(R_fix @ K, dtype=dt) * revolute_mask,
        RKK=torch.tensor(R_fix @ K @ K, dtype=dt) * revolute_mask,
        p_fix=torch.tensor(fix[:, :3, 3], dtype=dt),
        axis=torch.tensor(axes, dtype=dt),
        R_fix_axis=torch.tensor(np.einsum("jab,jb->ja", R_fix, axes), dtype=dt),
        prismatic=torch.tensor([[0.0 if r else 1.0] for r in revolute], dtype=dt),
        revolute=revolute,
    )


def _topological_joints(urdf: UrdfModel) -> list[UrdfJoint]:
    by_parent: dict[str, list[UrdfJoint]] = {}
    for joint in urdf.joints.values():
        by_parent.setdefault(joint.parent, []).append(joint)
    order, stack = [], [urdf.root_link]
    while stack:
        link = stack.pop()
        for joint in by_parent.get(link, []):
            order.append(joint)
            stack.append(joint.child)
    return order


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
