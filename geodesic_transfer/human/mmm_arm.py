"""The human arm of the MMM reference model, built on the same engine as the robots.

The upper-body path of the MMM model (pelvis root -> BP -> BT -> collar -> clavicle -> arm ->
hand TCP) is built programmatically as a :class:`~geodesic_transfer.robot.urdf.UrdfModel` from
the tables in :mod:`.mmm_tables`, scaled to the subject (lengths x height, masses x mass,
inertias x mass x height^2). :class:`HumanArm` is a :class:`~geodesic_transfer.robot.model.RobotArm`
on that tree, so FK, Jacobians and the mass matrix M(q) come from the robot code.

Frames and conventions (found in ``mmm.xml`` and confirmed by the C3D markers)
---------------------------------------------------------------------------------
* Root frame ``root_link`` = the MMM ``root_joint`` node (pelvis); its world pose per frame is
  the motion's ``root_position`` / ``root_rotation``. Axes: **x = subject's right, y = forward,
  z = up** (the right hip/shoulder lie at +x; STRN is at +y, T10/C7 at -y; the head is at +z).
* All MMM node frames are axis-aligned with the root at the zero configuration (no fixed
  rotations in the torso or arm). The arm base (``'RSsegment_link'`` / ``'LSsegment_link'``, the
  shoulder frame) sits at the shoulder joint centre with the thorax axes: x right, y forward,
  z up; at q = 0 the arm hangs straight down (-z), elbow at (0, 0, -0.188 L), wrist at
  (0, 0, -0.333 L) in the shoulder frame.
* Right arm, chain order RSx -> RSz -> RSy -> REx -> REz -> RWx -> RWy: RSx > 0 swings the arm
  forward (flexion), RSy < 0 abducts it (towards +x), RSz rotates the upper arm about its long
  axis, REx > 0 flexes the elbow.
* Left arm: the mirror image in the sagittal plane (x -> -x). With
  ``S = diag(1, -1, -1, 1, -1, 1, -1)`` (x-axis joints keep their sign, y/z joints flip), the
  left arm at ``S q`` is the right arm at ``q`` reflected: ``p_L = diag(-1, 1, 1) p_R`` and
  ``M_L(S q) = S M_R(q) S`` (:data:`MIRROR_SIGNS`).
* TCP ``'Hand R TCP'``: (-15, 0, -37) mm x L from the wrist (RWy) frame, rolled by 180 deg
  (left: x = +15 mm).
* Clavicle joints (RSC*) are not recorded in the KIT motion files: they stay 0. Torso joints
  BPx, BPz, BPy, BTx, BTz, BTy (chain order) are recorded; :attr:`HumanArm.torso_chain` places
  the arm base in the root frame from them.
* Segment masses sit on the DISTAL node of each segment (upper arm on ``REsegment_link`` with
  its CoM +0.106 L back up towards the shoulder, forearm on ``RWsegment_link``, hand on
  ``Hand R Palm``); the shoulder segment (on ``RSsegment_link``) does not move with the arm
  joints and so does not enter M(q).

Link names: an MMM node ``'X_joint'`` becomes link ``'X_link'`` (``'RSx_link'``,
``'REsegment_link'``, ``'root_link'``); hand nodes keep their names (``'Hand R Root'``,
``'Hand R Palm'``, ``'Hand R TCP'``). Joint names are the MMM names (``'RSx_joint'``), as in the
motion files.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from geodesic_transfer.errors import MotionError, RobotModelError
from geodesic_transfer.human import mmm_tables as tables
from geodesic_transfer.motion.types import Motion, matrix_to_root_angles
from geodesic_transfer.robot.chain import KinematicChain
from geodesic_transfer.robot.model import RobotArm
from geodesic_transfer.robot.urdf import UrdfInertial, UrdfJoint, UrdfLink, UrdfModel, rpy_to_matrix

__all__ = [
    "HumanArm",
    "MIRROR_SIGNS",
    "ROOT_LINK",
    "mmm_arm",
    "mmm_upper_body_urdf",
    "link_name",
    "urdf_to_string",
    "world_arm_points",
]

ROOT_LINK = "root_link"
#: Sign flips taking a right-arm configuration to the mirrored left-arm one (chain order).
MIRROR_SIGNS = (1.0, -1.0, -1.0, 1.0, -1.0, 1.0, -1.0)
_SIDES = ("right", "left")
_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def link_name(node: str) -> str:
    """URDF link name of an MMM node: ``'RSx_joint'`` -> ``'RSx_link'``; hand nodes unchanged."""
    if node == "root":
        return ROOT_LINK
    return node[: -len("_joint")] + "_link" if node.endswith("_joint") else node


def _joint_name(node: str) -> str:
    return node if node.endswith("_joint") else node + "_joint"


def _side_name(node: str, side: str) -> str:
    """Right-side node name -> the name on ``side`` (R... -> L..., 'Hand R' -> 'Hand L')."""
    if side == "right":
        return node
    if node.startswith("Hand R "):
        return "Hand L " + node[len("Hand R ") :]
    if node.startswith("R"):
        return "L" + node[1:]
    return node


def _check_side(side: str) -> str:
    if side not in _SIDES:
        raise RobotModelError(f"side must be 'right' or 'left', got {side!r}.")
    return side


def _check_positive(value: float, what: str, unit: str, example: str) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise RobotModelError(f"{what} must be a positive number of {unit}, got {value!r}; e.g. {example}.")
    return value


def _T(offset, rotation=None) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = offset
    if rotation is not None:
        T[:3, :3] = rotation
    return T


def mmm_upper_body_urdf(side: str, height: float, mass: float, *, include_clavicle: bool = False) -> UrdfModel:
    """The MMM root -> torso -> ``side`` arm -> hand TCP tree, scaled to the subject.

    ``height`` in m scales lengths, ``mass`` in kg scales masses, ``mass * height**2`` scales
    inertias. With ``include_clavicle=False`` the clavicle joints RSCz/RSCy are fixed at 0 (the
    KIT motions do not record them); otherwise they are revolute joints.
    """
    _check_side(side)
    L = _check_positive(height, "height", "metres", "1.83")
    M = _check_positive(mass, "mass", "kilograms", "100")
    mirror = np.array([-1.0, 1.0, 1.0]) if side == "left" else np.ones(3)
    inertials = {
        _side_name(s.node, side): UrdfInertial(
            mass=s.mass * M,
            com=np.asarray(s.com) * mirror * L,
            inertia=np.diag(s.inertia) * M * L**2,
        )
        for s in tables.SEGMENT_INERTIAS
    }
    links: dict[str, UrdfLink] = {ROOT_LINK: UrdfLink(ROOT_LINK, None, (), ())}
    joints: dict[str, UrdfJoint] = {}

    def add(node: str, parent: str, T: np.ndarray, kind: str, axis=(1.0, 0.0, 0.0), limits=None):
        link = link_name(node)
        links[link] = UrdfLink(link, inertials.get(node), (), ())
        lower, upper = limits if limits is not None else (None, None)
        joints[_joint_name(node)] = UrdfJoint(
            _joint_name(node),
            kind,
            link_name(parent),
            link,
            T,
            np.asarray(axis, dtype=float),
            lower,
            upper,
            None,
            None,
            None,
        )

    for spec in tables.TORSO_NODES + tables.RIGHT_ARM_NODES:
        assert spec.parent is not None, f"{spec.name}: the tables' nodes below the root name their parent"
        node, parent = _side_name(spec.name, side), _side_name(spec.parent, side)
        T = _T(np.asarray(spec.offset) * mirror * L)
        if spec.axis is None:
            add(node, parent, T, "fixed")
            continue
        assert spec.limits is not None, f"{spec.name}: the tables' joints have limits"
        lo, hi = spec.limits
        if side == "left" and spec.axis in ("y", "z"):
            lo, hi = -hi, -lo  # reflection x -> -x flips rotations about y and z
        is_clavicle = spec.name in tables.CLAVICLE_JOINTS
        kind = "fixed" if is_clavicle and not include_clavicle else "revolute"
        add(node, parent, T, kind, _AXES[spec.axis], None if kind == "fixed" else (lo, hi))
    hand_root = _side_name("Hand R Root", side)
    tcp = _side_name("Hand R TCP", side)
    T_tcp = _T(np.asarray(tables.TCP_OFFSET) * mirror * L, rpy_to_matrix(*tables.TCP_RPY))
    add(tcp, hand_root, T_tcp, "fixed")
    return UrdfModel(f"mmm_{side}_arm", f"<mmm {side} arm, L={L} m, M={M} kg>", links, joints)


class HumanArm(RobotArm):
    """One arm of the MMM reference model scaled to a subject: a :class:`RobotArm`.

    Degrees of freedom (chain order, motion-file names): ``'RSx_joint', 'RSz_joint',
    'RSy_joint', 'REx_joint', 'REz_joint', 'RWx_joint', 'RWy_joint'`` (left: ``'LS...'``);
    with ``include_clavicle=True`` ``'RSCz_joint', 'RSCy_joint'`` come first (9 DoF).
    Base link: the shoulder frame ``'RSsegment_link'`` (with the clavicle: the thorax frame
    ``'collarSegment_link'``); end link ``'Hand R TCP'``. :attr:`torso_chain` runs from
    ``'root_link'`` (pelvis) to the base with the 6 torso joints BPx, BPz, BPy, BTx, BTz, BTy.
    Units: m, kg, rad; M(q) in kg m^2.
    """

    def __init__(self, side: str, height: float, mass: float, *, include_clavicle: bool = False):
        _check_side(side)
        urdf = mmm_upper_body_urdf(side, height, mass, include_clavicle=include_clavicle)
        p = tables.side_prefix(side)
        shoulder = link_name(f"{p}Ssegment_joint")
        base = link_name("collarSegment_joint") if include_clavicle else shoulder
        super().__init__(
            urdf,
            base,
            _side_name("Hand R TCP", side),
            robot="mmm",
            arm=side,
            shoulder_link=shoulder,
        )
        self.side = side
        self.prefix = p
        self.height = float(height)
        self.mass = float(mass)
        self.include_clavicle = bool(include_clavicle)
        self.tcp_link = self.end_link
        self.elbow_link = link_name(f"{p}Esegment_joint")
        self.wrist_link = link_name(f"{p}Wsegment_joint")
        self.palm_link = _side_name("Hand R Palm", side)
        self.torso_chain = KinematicChain(urdf, ROOT_LINK, base, name=f"mmm/{side}/torso")

    # --- description -------------------------------------------------------------------------
    def __repr__(self) -> str:
        return (
            f"HumanArm(side={self.side!r}, height={self.height} m, mass={self.mass} kg, "
            f"dof={self.dof}, base={self.base_link!r}, end={self.end_link!r})"
        )

    @property
    def mirror_signs(self) -> torch.Tensor:
        """(d,) signs mapping a right-arm configuration to the mirrored left-arm one."""
        clavicle = [-1.0, -1.0] if self.include_clavicle else []  # RSCz, RSCy
        return torch.tensor(clavicle + list(MIRROR_SIGNS), dtype=torch.float64)

    def marker_points(self, names: Sequence[str] | None = None) -> dict[str, tuple[str, np.ndarray]]:
        """Model markers: C3D name -> (link, offset (3,) m in that link's frame).

        Default: every marker of :data:`.mmm_tables.MARKERS` on this side and the centre line
        (e.g. 'RHTS', 'RWTS', 'RWPS', 'RFRA', ..., 'STRN', 'C7', 'L3').
        """
        mirror = np.array([-1.0, 1.0, 1.0]) if self.side == "left" else np.ones(3)
        out = {}
        for m in tables.MARKERS:
            name = self.prefix + m.name if m.side_free else m.name
            if self.side == "left" and m.left_offset is not None:
                offset = np.asarray(m.left_offset)
            elif m.side_free:
                offset = np.asarray(m.offset) * mirror
            else:  # centre-line markers (STRN, C7, ...) are the same for both sides
                offset = np.asarray(m.offset)
            out[name] = (link_name(_side_name(m.node, self.side)), offset * self.height)
        if names is None:
            return out
        unknown = [n for n in names if n not in out]
        if unknown:
            raise RobotModelError(f"unknown marker(s) {unknown} for the {self.side} MMM arm; known: {', '.join(out)}.")
        return {n: out[n] for n in names}

    # --- motion -> configurations ---------------------------------------------------------------
    def arm_configuration(self, motion: Motion) -> torch.Tensor:
        """The arm joints of ``motion`` in chain order, (T, d) float64 rad (clavicle: 0)."""
        cols = []
        for name in self.joint_names:
            if motion.has_joint(name):
                cols.append(motion.joint(name))
            elif name.startswith(f"{self.prefix}SC"):
                cols.append(np.zeros(motion.num_frames))
            else:
                raise MotionError(
                    f"{motion.source}: the {self.side} arm joint {name!r} is not in the motion; "
                    f"its joints are: {' '.join(motion.joint_names)}. Transfer the other arm if "
                    "the motion has its joints (--arm / scene.motion.arm), or use a recording "
                    "with the full MMM arm."
                )
        return torch.tensor(np.stack(cols, axis=1), dtype=torch.float64)

    def torso_configuration(self, motion: Motion) -> torch.Tensor:
        """BPx, BPz, BPy, BTx, BTz, BTy of ``motion`` (chain order), (T, 6) float64 rad."""
        return torch.tensor(motion.select_joints(self.torso_chain.joint_names), dtype=torch.float64)

    def root_poses(self, motion: Motion) -> torch.Tensor:
        """``T_world_root`` (T, 4, 4) from the motion's root position (m) and rotation."""
        T = np.zeros((motion.num_frames, 4, 4))
        T[:, :3, :3] = motion.root_rotation
        T[:, :3, 3] = motion.root_position
        T[:, 3, 3] = 1.0
        return torch.tensor(T, dtype=torch.float64)

    def base_poses(self, motion: Motion) -> torch.Tensor:
        """``T_world_base`` (T, 4, 4): world pose of the arm base (shoulder frame) per frame."""
        T_root_base = self.torso_chain.link_pose(self.torso_configuration(motion))
        return self.root_poses(motion) @ T_root_base

    def world_link_poses(self, motion: Motion, link: str | None = None) -> torch.Tensor:
        """``T_world_link`` (T, 4, 4) of any link of the tree (default: the TCP) per frame."""
        link = link or self.end_link
        self.link_index(link)
        if not self._below_base(link):
            T_root_link = self.torso_chain.link_pose(self.torso_configuration(motion), link)
            return self.root_poses(motion) @ T_root_link
        return self.base_poses(motion) @ self.link_pose(self.arm_configuration(motion), link)

    def _below_base(self, link: str) -> bool:
        return link == self.base_link or any(j.parent == self.base_link for j in self.urdf.path_to_root(link))

    def world_points(self, motion: Motion, links: Sequence[str], points) -> torch.Tensor:
        """World positions (T, P, 3) m of points fixed on ``links`` (points (P, 3) m, link frames).

        Composes root pose x torso FK (recorded torso joints) x arm FK (recorded arm joints);
        links above the arm base (pelvis, thorax, clavicle base) use the torso chain only.
        """
        points = torch.as_tensor(np.asarray(points, dtype=np.float64)).reshape(-1, 3)
        if len(links) != points.shape[0]:
            raise RobotModelError(f"{len(links)} links but {points.shape[0]} points given.")
        for link in links:
            self.link_index(link)
        T_root = self.root_poses(motion)
        q_torso = self.torso_configuration(motion)
        out = torch.empty(motion.num_frames, len(links), 3, dtype=torch.float64)
        below = [i for i, n in enumerate(links) if self._below_base(n)]
        above = [i for i, n in enumerate(links) if not self._below_base(n)]
        if below:
            T_base = T_root @ self.torso_chain.link_pose(q_torso)
            x = self.point_positions(self.arm_configuration(motion), [links[i] for i in below], points[below])
            out[:, below] = _transform(T_base, x)
        if above:
            x = self.torso_chain.point_positions(q_torso, [links[i] for i in above], points[above])
            out[:, above] = _transform(T_root, x)
        return out

    # --- export ------------------------------------------------------------------------------
    def to_urdf_string(self) -> str:
        """The scaled upper-body tree as URDF text (e.g. for pinocchio or a viewer)."""
        return urdf_to_string(self.urdf)


def _transform(T: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """Apply poses T (B, 4, 4) to points x (B, P, 3)."""
    return torch.einsum("tij,tpj->tpi", T[:, :3, :3], x) + T[:, None, :3, 3]


def urdf_to_string(model: UrdfModel) -> str:
    """Serialise a :class:`UrdfModel` (links with inertials, joints) to URDF XML text."""

    def f(x) -> str:
        return " ".join(repr(float(v)) for v in x)

    lines = [f'<robot name="{model.name}">']
    for link in model.links.values():
        lines.append(f'  <link name="{link.name}">')
        if link.inertial is not None:
            I = [[repr(float(v)) for v in row] for row in link.inertial.inertia]
            lines += [
                "    <inertial>",
                f'      <origin xyz="{f(link.inertial.com)}" rpy="0 0 0"/>',
                f'      <mass value="{float(link.inertial.mass)!r}"/>',
                f'      <inertia ixx="{I[0][0]}" ixy="{I[0][1]}" ixz="{I[0][2]}" '
                f'iyy="{I[1][1]}" iyz="{I[1][2]}" izz="{I[2][2]}"/>',
                "    </inertial>",
            ]
        lines.append("  </link>")
    for joint in model.joints.values():
        rpy = matrix_to_root_angles(joint.T_parent_joint[:3, :3])
        lines += [
            f'  <joint name="{joint.name}" type="{joint.type}">',
            f'    <parent link="{joint.parent}"/>',
            f'    <child link="{joint.child}"/>',
            f'    <origin xyz="{f(joint.T_parent_joint[:3, 3])}" rpy="{f(rpy)}"/>',
        ]
        if joint.type != "fixed":
            lines.append(f'    <axis xyz="{f(joint.axis)}"/>')
        if joint.lower is not None and joint.upper is not None:
            lines.append(
                f'    <limit lower="{float(joint.lower)!r}" upper="{float(joint.upper)!r}" effort="0" velocity="0"/>'
            )
        lines.append("  </joint>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def mmm_arm(side: str, height: float, mass: float, include_clavicle: bool = False) -> HumanArm:
    """The ``side`` ("right" | "left") MMM arm for a subject of ``height`` m and ``mass`` kg."""
    return HumanArm(side, height, mass, include_clavicle=include_clavicle)


def world_arm_points(motion: Motion, side: str, arm: HumanArm | None = None) -> dict[str, np.ndarray]:
    """World positions (T, 3) m of 'shoulder', 'elbow', 'wrist' joint centres and 'tcp'.

    ``arm`` defaults to :func:`mmm_arm` for the motion's subject height and mass.
    """
    arm = arm or mmm_arm(side, motion.subject_height, motion.subject_mass)
    if arm.side != side:
        raise RobotModelError(f"arm is the {arm.side} arm but side={side!r} was asked for.")
    names = ("shoulder", "elbow", "wrist", "tcp")
    links = [arm.shoulder_link, arm.elbow_link, arm.wrist_link, arm.tcp_link]
    x = arm.world_points(motion, links, np.zeros((4, 3))).numpy()
    return {n: x[:, i] for i, n in enumerate(names)}
