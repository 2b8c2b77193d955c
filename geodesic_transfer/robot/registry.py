"""Robots that ship with Python packages, and :func:`load_robot`.

ARMAR-6 comes from the PyPI package ``armar`` (CC BY-NC 4.0; never copied into this
repository). Its file has a stray comma in the ``rpy`` of ``arm_t34_joint_r0/r1``, repaired
by :func:`~geodesic_transfer.robot.urdf.sanitize_urdf_text`. ``*_r1`` is the RIGHT arm and
``*_r0`` the LEFT (r1 is r0 rotated 180 deg about the torso z axis, not mirrored).

Continuous joints t23, t45, t67 have no limits in the file. The real ARMAR-6 arm joints
2, 4 and 6 rotate endlessly (Asfour et al., "ARMAR-6", IEEE RAM 2019), so any bound is a
modelling choice. We give them one revolution, [-pi, pi]: the widest interval on which an
angle is a single chart of the joint (beyond it two joint values mean the same pose, and
the cables of the real robot would wind up). Override with ``limits=`` or, in experiment
YAML, ``robot.limits``.
"""

from __future__ import annotations

import importlib.metadata
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import torch

from geodesic_transfer.errors import RobotModelError
from geodesic_transfer.robot.model import RobotArm
from geodesic_transfer.robot.urdf import load_urdf

CONTINUOUS_JOINT_LIMIT = math.pi
ARMAR6_TORSO_RANGE = (-0.365, 0.0)


@dataclass(frozen=True)
class ArmSpec:
    base_link: str
    end_link: str
    shoulder_link: str
    default_limits: Mapping[str, tuple[float, float]] = field(default_factory=dict)


@dataclass(frozen=True)
class RobotSpec:
    name: str
    description: str
    arms: Mapping[str, ArmSpec]

    def urdf_path(self) -> Path:
        return _URDF_LOCATORS[self.name]()


def _armar6_urdf() -> Path:
    try:
        import armar
    except ImportError as error:  # pragma: no cover - armar is a dependency
        raise RobotModelError("ARMAR-6 needs the package 'armar': pip install armar==1.1.0") from error
    return Path(armar.get_path_to_urdf_file("armar6"))


def _package_file(distribution: str, suffix: str, extra: str = "robots") -> Path:
    """The installed file ``suffix`` of ``distribution``, which the optional extra ``extra`` of
    geodesic-transfer brings (the robot data are large: not installed by default)."""
    try:
        files = importlib.metadata.distribution(distribution).files or []
    except importlib.metadata.PackageNotFoundError as error:
        raise RobotModelError(
            f"this robot's URDF comes with the optional extra [{extra}] (the package '{distribution}'): "
            f"pip install 'geodesic-transfer[{extra}]'"
        ) from error
    for f in files:
        if str(f).endswith(suffix):
            return Path(str(importlib.metadata.distribution(distribution).locate_file(f)))
    raise RobotModelError(f"'{suffix}' not found in the installed package '{distribution}'.")


def _armar6_arm(side: str) -> ArmSpec:
    r = {"left": "r0", "right": "r1"}[side]
    continuous = {
        f"arm_{j}_joint_{r}": (-CONTINUOUS_JOINT_LIMIT, CONTINUOUS_JOINT_LIMIT) for j in ("t23", "t45", "t67")
    }
    # the shoulder is joint t23 (t12 is the clavicle-like joint the MMM arm has no counterpart of)
    return ArmSpec("torso", f"hand_fixed_{r}", f"arm_t23_{r}", continuous)


_URDF_LOCATORS = {
    "armar6": _armar6_urdf,
    "panda": lambda: _package_file("example-robot-data", "panda_description/urdf/panda.urdf"),
}

ROBOTS: dict[str, RobotSpec] = {
    "armar6": RobotSpec(
        "armar6",
        "KIT ARMAR-6 humanoid (package 'armar'), 8-DoF arms, base 'torso'",
        {"right": _armar6_arm("right"), "left": _armar6_arm("left")},
    ),
    "panda": RobotSpec(
        "panda",
        "Franka Emika Panda (extra [robots]: package 'example-robot-data'), 7-DoF, fingers frozen",
        {"arm": ArmSpec("panda_link0", "panda_hand", "panda_link1")},
    ),
}


def available_robots() -> dict[str, tuple[str, ...]]:
    """Robot names and their arms."""
    return {name: tuple(spec.arms) for name, spec in ROBOTS.items()}


def robots_report() -> dict[str, dict]:
    """What ``geodesic-transfer robots`` prints: per ``robot/arm`` its joints, limits, arm
    length and the diagonal of M(q) at mid-range; a robot whose data are not installed (an
    optional extra) gets ``{"unavailable": how to install it}``."""

    report: dict[str, dict] = {}
    for name, arms in available_robots().items():
        for arm_name in arms:
            try:
                arm = load_robot(name, arm_name)
            except RobotModelError as error:
                report[f"{name}/{arm_name}"] = {"unavailable": str(error)}
                continue
            q = ((arm.lower + arm.upper) / 2)[None]
            report[f"{name}/{arm_name}"] = {
                "dof": arm.dof,
                "joints": list(arm.joint_names),
                "lower": [round(v, 4) for v in arm.lower.tolist()],
                "upper": [round(v, 4) for v in arm.upper.tolist()],
                "arm_length_m": round(arm.arm_length(), 4),
                "mass_matrix_diag_at_mid_range": [round(v, 5) for v in torch.diagonal(arm.mass_matrix(q)[0]).tolist()],
            }
    return report


def load_robot(
    name: str | Path = "armar6",
    arm: str | None = None,
    *,
    base_link: str | None = None,
    end_link: str | None = None,
    limits: Mapping[str, tuple[float, float]] | None = None,
    frozen_joints: Mapping[str, float] | None = None,
    torso_height: float | None = None,
) -> RobotArm:
    """Load one arm of a known robot, or of any URDF file.

    Args:
        name: "armar6", "panda", or a path to a ``.urdf`` file (then ``base_link`` and
            ``end_link`` are required).
        arm: "right" or "left" for ARMAR-6 (default "right"); "arm" for the Panda.
        limits: joint limits overriding the file's (and the defaults for continuous joints).
        frozen_joints: values of movable joints outside the arm (default 0, within limits).
        torso_height: ARMAR-6 prismatic ``torso_joint`` value in [-0.365, 0] m (default:
            ``frozen_joints['torso_joint']`` where given, else 0); ARMAR-6 only.
    """
    frozen = dict(frozen_joints or {})
    path = Path(str(name))
    if torso_height is not None and str(name) != "armar6":
        raise RobotModelError(
            f"torso_height={torso_height} applies to ARMAR-6 only; for '{name}' freeze the joint "
            "with frozen_joints={'joint_name': value}.",
            argument="torso_height",
        )
    if str(name) not in ROBOTS:
        if path.suffix.lower() == ".urdf" or path.exists():
            if not path.is_file():
                raise RobotModelError(f"URDF file '{path}' does not exist.")
            if base_link is None or end_link is None:
                raise RobotModelError(f"loading the URDF '{path}' needs base_link= and end_link= to pick the arm.")
            urdf = load_urdf(path)
            return RobotArm(
                urdf,
                base_link,
                end_link,
                robot=path.stem,
                arm=arm or "arm",
                frozen_joints=frozen,
                limits=limits,
            )
        raise RobotModelError(
            f"unknown robot '{name}'; known robots are: "
            + "; ".join(f"{n} (arms: {', '.join(s.arms)})" for n, s in ROBOTS.items())
            + "; or pass the path of a .urdf file."
        )
    spec = ROBOTS[str(name)]
    arm = arm or next(iter(spec.arms))
    if arm not in spec.arms:
        raise RobotModelError(
            f"robot '{name}' has no arm '{arm}'; valid arms are: {', '.join(spec.arms)}", argument="arm"
        )
    arm_spec = spec.arms[arm]
    urdf = load_urdf(spec.urdf_path())
    base, end = base_link or arm_spec.base_link, end_link or arm_spec.end_link
    known = base in urdf.links and end in urdf.links  # else the arm's own checks say what is wrong
    on_chain = {j.name for j in urdf.path_between(base, end) or []} if known else set()
    if spec.name == "armar6":
        if torso_height is not None:
            lo, hi = ARMAR6_TORSO_RANGE
            if not lo <= torso_height <= hi:
                raise RobotModelError(
                    f"torso_height {torso_height} m is outside ARMAR-6's torso_joint range [{lo}, {hi}].",
                    argument="torso_height",
                )
            if "torso_joint" in frozen and frozen["torso_joint"] != torso_height:
                raise RobotModelError(
                    f"torso_height={torso_height} and frozen_joints['torso_joint']={frozen['torso_joint']} "
                    "disagree; give the torso height once.",
                    argument="torso_height",
                )
            if "torso_joint" in on_chain:
                raise RobotModelError(
                    f"torso_height={torso_height}: the torso joint is a joint of the chain "
                    f"{base} -> {end}, so it moves; drop torso_height.",
                    argument="torso_height",
                )
        if "torso_joint" not in on_chain:
            frozen.setdefault("torso_joint", 0.0 if torso_height is None else torso_height)
    # the robot's default limits (of its continuous joints) where the chosen chain has the joint
    merged_limits = {j: v for j, v in arm_spec.default_limits.items() if j in on_chain}
    merged_limits.update(limits or {})
    return RobotArm(
        urdf,
        base,
        end,
        robot=spec.name,
        arm=arm,
        shoulder_link=arm_spec.shoulder_link,
        frozen_joints=frozen,
        limits=merged_limits,
    )
