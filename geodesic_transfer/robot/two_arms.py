"""Both arms of a robot as one configuration space: q = (q_right, q_left), 2d joints.

The two chains share their base link (``torso`` for ARMAR-6, held at one torso height), so
every link pose, point and Jacobian is in that one base frame. The model is a
:class:`~geodesic_transfer.robot.model.RobotArm` with 2d degrees of freedom and a branched
joint tree: a link of the right arm is moved by the right arm's joints only, a link of the
left arm by the left arm's only, the torso, head and platform by none. Joint frames, link
anchors and the constant link transforms are those of the two one-arm chains side by side
(the left arm's anchors shifted by d), and :meth:`TwoArmModel.joint_mask` replaces the
serial "joint k <= anchor" rule by "joint k is an ancestor of the anchor frame", so the
point Jacobians of :class:`~geodesic_transfer.robot.chain.KinematicChain` hold zeros in the
other arm's columns.

The arms share no moving link, so the kinetic energy is the sum of the two arms' and

    M(q) = diag(M_right(q_right), M_left(q_left))   (16 x 16 for ARMAR-6),

which pinocchio's CRBA of the combined model (torso and head locked) confirms to 1e-9.
"""

from __future__ import annotations

from collections.abc import Mapping

import torch

from geodesic_transfer.errors import ConfigurationError, RobotModelError
from geodesic_transfer.robot.frames import JointFrames
from geodesic_transfer.robot.kinematics_cache import forget_at_block_exit
from geodesic_transfer.robot.model import RobotArm
from geodesic_transfer.robot.registry import ROBOTS, load_robot

ARM_ORDER = ("right", "left")


class BlockMassMatrix:
    """``q (B, 2d) -> M(q) (B, 2d, 2d)``: the two arms' mass matrices on the diagonal."""

    def __init__(self, model: TwoArmModel):
        self.model = model

    def __call__(self, q: torch.Tensor, frames: JointFrames | None = None) -> torch.Tensor:
        model = self.model
        q2 = model.check_configuration(q)
        frames = frames or model.joint_frames(q)
        blocks = []
        for arm, part, sub in zip(model.arms, model.parts(q2), model.split_frames(frames), strict=True):
            blocks.append(arm.mass_matrix(part, sub))
        (M_a, M_b), d = blocks, model.arms[0].dof
        zeros = M_a.new_zeros(q2.shape[0], d, model.dof - d)
        M = torch.cat([torch.cat([M_a, zeros], 2), torch.cat([zeros.transpose(1, 2), M_b], 2)], 1)
        return M if q.dim() == 2 else M[0]


class TwoArmModel(RobotArm):
    """Two arms of one robot (``arms``: right then left) as one 2d-joint model.

    ``robot`` names the robot, ``arm`` is ``"both"``; :meth:`parts` splits q (B, 2d) into the
    two arms' configurations, :meth:`join` joins them. Everything a one-arm model offers
    (``joint_frames``, ``link_transforms``, ``point_positions``, ``point_jacobians``,
    ``jacobian``, ``mass_matrix``, ``lower``/``upper``, ``to_world``) is defined on the joint
    configuration, so metrics, collision providers and the solver take it as they take one arm.
    """

    branched = True  # a joint moves the links of its own arm only (joint_mask)

    def __init__(self, right: RobotArm, left: RobotArm):
        if right.urdf is not left.urdf and right.urdf.source != left.urdf.source:
            raise RobotModelError(
                f"{right.name} and {left.name} come from different URDF files; load both arms of one robot."
            )
        if right.base_link != left.base_link:
            raise RobotModelError(
                f"the two arms have different base links ({right.base_link}, {left.base_link}); "
                "a two-arm model needs one shared base frame."
            )
        if right.link_names != left.link_names:
            raise RobotModelError("the two arms list different links; load both from the same URDF.")
        shared = set(right.joint_names) & set(left.joint_names)
        if shared:
            raise RobotModelError(
                f"the two arms share the joints {', '.join(sorted(shared))}; a two-arm model needs disjoint arms "
                "(a moving torso joint belongs to neither)."
            )
        arm_joints = set(right.joint_names) | set(left.joint_names)
        frozen = {n: v for n, v in {**right.frozen_values, **left.frozen_values}.items() if n not in arm_joints}
        for name in frozen:
            a, b = right.frozen_values.get(name), left.frozen_values.get(name)
            if a is not None and b is not None and a != b:
                raise RobotModelError(f"the two arms hold the joint {name} at different values ({a}, {b}).")
        self.arms = (right, left)
        self.urdf = right.urdf
        self.robot = right.robot
        self.arm = "both"
        self.name = f"{right.robot}/both"
        self.base_link, self.end_link = right.base_link, right.end_link
        self.shoulder_link = right.shoulder_link
        self.joints = right.joints + left.joints
        self.frozen_values = frozen
        self._lower = torch.cat([right._lower, left._lower])
        self._upper = torch.cat([right._upper, left._upper])
        self._velocity = torch.cat([right._velocity, left._velocity])
        self._revolute = tuple(right._revolute) + tuple(left._revolute)
        d = right.dof
        anchors, T_link = [], []
        for i, name in enumerate(right.link_names):
            a_r, a_l = right.link_anchor[i], left.link_anchor[i]
            if a_r >= 0 and a_l >= 0:  # pragma: no cover - excluded by the disjoint joints
                raise RobotModelError(f"link {name} moves with both arms.")
            if a_r >= 0:
                anchors.append(a_r)
                T_link.append(right._T_link[i])
            elif a_l >= 0:
                anchors.append(a_l + d)
                T_link.append(left._T_link[i])
            else:
                if not torch.allclose(right._T_link[i], left._T_link[i], atol=1e-12, rtol=0):
                    raise RobotModelError(f"the two arms place the static link {name} differently.")
                anchors.append(-1)
                T_link.append(right._T_link[i])
        self.link_names = right.link_names
        self.link_anchor = tuple(anchors)
        self._anchor = torch.tensor(anchors, dtype=torch.long)
        self._T_link = torch.stack(T_link)
        for attr in ("_R_fix", "_RK", "_RKK", "_p_fix", "_axis", "_R_fix_axis", "_prismatic"):
            setattr(self, attr, torch.cat([getattr(right, attr), getattr(left, attr)]))
        side = torch.cat([torch.zeros(d, dtype=torch.long), torch.ones(left.dof, dtype=torch.long)])
        self._side = side
        self._first = torch.tensor([0] * d + [d] * left.dof, dtype=torch.long)
        self._frames_cache = None
        self._finite_last = None
        self._link_index = {n: i for i, n in enumerate(self.link_names)}
        self._cache = {}
        self._mass_matrix = BlockMassMatrix(self)  # type: ignore[assignment]
        self._T_base_world = None

    # --- the two arms ----------------------------------------------------------------------
    @property
    def split(self) -> int:
        """Number of joints of the first (right) arm: q[:, :split] is q_right."""
        return self.arms[0].dof

    def parts(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(q_right, q_left) of q (..., 2d)."""
        return q[..., : self.split], q[..., self.split :]

    def join(self, q_right: torch.Tensor, q_left: torch.Tensor) -> torch.Tensor:
        """q (..., 2d) of the two arms' configurations (..., d) each."""
        q_right, q_left = torch.as_tensor(q_right), torch.as_tensor(q_left)
        if q_right.shape[-1] != self.arms[0].dof or q_left.shape[-1] != self.arms[1].dof:
            raise ConfigurationError(
                f"join takes ({self.arms[0].dof},) and ({self.arms[1].dof},) joint vectors, got "
                f"{tuple(q_right.shape)} and {tuple(q_left.shape)}."
            )
        return torch.cat([q_right, q_left], -1)

    def split_frames(self, frames: JointFrames) -> tuple[JointFrames, JointFrames]:
        """The joint frames of each arm (views of the joint model's)."""
        s = self.split
        return (
            JointFrames(frames.rotation[:, :s], frames.origin[:, :s], frames.axis[:, :s]),
            JointFrames(frames.rotation[:, s:], frames.origin[:, s:], frames.axis[:, s:]),
        )

    def arm_of_link(self, name: str) -> str | None:
        """ "right", "left" or None (a link neither arm moves)."""
        a = self.link_anchor[self.link_index(name)]
        return None if a < 0 else ARM_ORDER[int(a >= self.split)]

    # --- kinematics ------------------------------------------------------------------------
    def joint_frames(self, q: torch.Tensor) -> JointFrames:
        """The joint frames of both arms (B, 2d, ...), base frame; memoised inside
        :func:`~geodesic_transfer.robot.kinematics_cache.shared_kinematics` as one arm's are."""
        cached = self._frames_cache
        if cached is not None and cached[0] is q and cached[1] == q._version:
            return cached[2]
        q2 = self.check_configuration(q)
        a, b = (arm.joint_frames(part) for arm, part in zip(self.arms, self.parts(q2), strict=True))
        frames = JointFrames(
            torch.cat([a.rotation, b.rotation], 1), torch.cat([a.origin, b.origin], 1), torch.cat([a.axis, b.axis], 1)
        )
        if forget_at_block_exit(self._forget_frames):
            self._frames_cache = (q, q._version, frames)
        return frames

    def joint_mask(self, anchor: torch.Tensor) -> torch.Tensor:
        """(P, 2d) bool: joint k moves anchor frame a iff both lie in one arm and k <= a."""
        joints = torch.arange(self.dof, device=anchor.device)
        first = self._first.to(anchor.device)[anchor.clamp(min=0)]
        return (joints[None, :] <= anchor[:, None]) & (joints[None, :] >= first[:, None]) & (anchor[:, None] >= 0)

    def arm_length(self, link: str | None = None) -> float:
        raise RobotModelError(
            f"{self.name} has two arms; ask one of them: model.arms[0].arm_length() (right) or model.arms[1] (left)."
        )

    def __repr__(self) -> str:
        return f"TwoArmModel({self.name!r}, base={self.base_link!r}, dof={self.dof})"


def load_two_arms(
    name: str = "armar6",
    *,
    limits: Mapping[str, tuple[float, float]] | None = None,
    torso_height: float | None = None,
) -> TwoArmModel:
    """Both arms of a registered two-armed robot (ARMAR-6: 16 joints, torso held at
    ``torso_height``, default 0) as one :class:`TwoArmModel`."""
    spec = ROBOTS.get(name)
    if spec is None or not all(side in spec.arms for side in ARM_ORDER):
        raise RobotModelError(
            f"robot '{name}' has no right and left arm; two-armed robots are: "
            + ", ".join(n for n, s in ROBOTS.items() if all(a in s.arms for a in ARM_ORDER))
        )
    arms = [load_robot(name, side, torso_height=torso_height) for side in ARM_ORDER]
    if limits:
        unknown = set(limits) - {j for arm in arms for j in arm.joint_names}
        if unknown:
            raise RobotModelError(
                f"limits name joints of neither arm: {', '.join(sorted(unknown))}; arm joints are: "
                + ", ".join(j for arm in arms for j in arm.joint_names)
            )
        arms = [
            load_robot(
                name,
                side,
                torso_height=torso_height,
                limits={j: v for j, v in limits.items() if j in arm.joint_names} or None,
            )
            for side, arm in zip(ARM_ORDER, arms, strict=True)
        ]
    return TwoArmModel(arms[0], arms[1])
