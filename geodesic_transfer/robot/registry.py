"""The robots the software knows, and :func:`load_robot`.

Every robot is a data entry (:mod:`geodesic_transfer.robot.entry`): the shipped ones are the
YAML files of ``geodesic_transfer/resources/robots/`` (``armar6``, ``panda``, ``g1``, ...), and
any other entry loads by its path (``load_robot("my_robot.yaml", "right")``). An entry names
the URDF, the arms (base and end links, the shoulder link of the retargeting, limits for
continuous joints, the configuration an arm is held at while the other moves), the values of
the joints outside the arms and the collision model file.

ARMAR-6 comes from the PyPI package ``armar`` (CC BY-NC 4.0; never copied into this
repository); its file has a stray comma in the ``rpy`` of ``arm_t34_joint_r0/r1``, repaired
by :func:`~geodesic_transfer.robot.urdf.sanitize_urdf_text`. Its continuous joints t23, t45,
t67 get one revolution, [-pi, pi], in its entry: the widest interval on which an angle is a
single chart of the joint. Override with ``limits=`` or, in experiment YAML, ``robot.limits``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import torch

from geodesic_transfer.errors import RobotModelError
from geodesic_transfer.resources import shipped_robot_entries
from geodesic_transfer.robot.entry import ArmSpec, RobotSpec, TorsoSpec, load_robot_entry
from geodesic_transfer.robot.model import RobotArm
from geodesic_transfer.robot.urdf import UrdfModel, load_urdf

CONTINUOUS_JOINT_LIMIT = math.pi


def _shipped() -> dict[str, RobotSpec]:
    robots = {}
    for stem, path in shipped_robot_entries().items():
        spec = load_robot_entry(path)
        if spec.name != stem:
            raise RobotModelError(f"{path}: name: '{spec.name}' must equal the file name '{stem}'.")
        robots[spec.name] = spec
    return robots


ROBOTS: dict[str, RobotSpec] = _shipped()


def register_robot(entry: str | Path) -> str:
    """Add the robot entry file ``entry`` (``.yaml``) to :data:`ROBOTS` under its ``name``, so
    that configs, collision models and the held other arm find it by name like a shipped
    robot; returns the name. The same file again is a no-op; another robot of a known name is
    refused."""
    path = Path(entry).resolve()
    if not path.is_file():
        raise RobotModelError(f"robot entry '{entry}' does not exist; give the path of a robot entry (.yaml).")
    spec = load_robot_entry(path)
    known = ROBOTS.get(spec.name)
    if known is not None and known != spec:
        raise RobotModelError(
            f"{path}: name: '{spec.name}' is already a known robot (known: {', '.join(ROBOTS)}); give the entry a "
            "name of its own."
        )
    ROBOTS[spec.name] = spec
    return spec.name


def has_collision_model(robot: str) -> bool:
    """Whether the known robot ``robot`` has a collision model file in its entry."""
    spec = ROBOTS.get(robot)
    return spec is not None and spec.collision is not None


def robot_spec(name: str | Path) -> RobotSpec:
    """The entry of a shipped robot by name, or of the entry file ``name`` (``.yaml``)."""
    if str(name) in ROBOTS:
        return ROBOTS[str(name)]
    path = Path(str(name))
    if path.suffix.lower() in (".yaml", ".yml"):
        return load_robot_entry(path)
    raise RobotModelError(
        f"unknown robot '{name}'; known robots are: "
        + "; ".join(f"{n} (arms: {', '.join(s.arms)})" for n, s in ROBOTS.items())
        + "; or give the path of a robot entry (.yaml) or of a .urdf file."
    )


def arm_joint_names(urdf: UrdfModel, arm: ArmSpec) -> list[str]:
    """The movable joints of an arm of an entry, base to end."""
    path = urdf.path_between(arm.base_link, arm.end_link)
    if path is None:
        raise RobotModelError(f"no chain between '{arm.base_link}' and '{arm.end_link}' in {urdf.source}.")
    return [j.name for j in path if j.type != "fixed"]


def held_joints(spec: RobotSpec, urdf: UrdfModel, except_arm: str) -> dict[str, float]:
    """Joint values of the arms other than ``except_arm`` that give a ``held`` configuration."""
    out: dict[str, float] = {}
    for side, arm in spec.arms.items():
        if side == except_arm or arm.held is None:
            continue
        names = arm_joint_names(urdf, arm)
        if len(names) != len(arm.held):
            raise RobotModelError(
                f"{spec.source or spec.name}: arms.{side}.held: {len(arm.held)} values given; the {side} arm has "
                f"{len(names)} joints ({', '.join(names)})."
            )
        out.update(zip(names, arm.held, strict=True))
    return out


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
    """Load one arm of a known robot, of a robot entry file, or of any URDF file.

    Args:
        name: a shipped robot ("armar6", "panda", "g1", ...), the path of a robot entry
            (``.yaml``, :mod:`~geodesic_transfer.robot.entry`) or of a ``.urdf`` file (then
            ``base_link`` and ``end_link`` are required).
        arm: "right" or "left" (default the entry's first arm); "arm" for the Panda.
        limits: joint limits overriding the file's (and the entry's, for continuous joints).
        frozen_joints: values of movable joints outside the arm (default: the entry's
            ``frozen_joints``, the other arm's ``held`` configuration, else 0 within limits).
        torso_height: the value of the entry's prismatic torso joint (ARMAR-6: ``torso_joint``
            in [-0.365, 0] m; default ``frozen_joints[joint]`` where given, else 0).
    """
    path = Path(str(name))
    if str(name) not in ROBOTS and path.suffix.lower() not in (".yaml", ".yml"):
        if torso_height is not None:
            raise RobotModelError(
                f"torso_height={torso_height} applies to robots with a torso joint in their entry; for '{name}' "
                "freeze the joint with frozen_joints={'joint_name': value}.",
                argument="torso_height",
            )
        if path.suffix.lower() == ".urdf" or path.exists():
            if not path.is_file():
                raise RobotModelError(f"URDF file '{path}' does not exist.")
            if base_link is None or end_link is None:
                raise RobotModelError(f"loading the URDF '{path}' needs base_link= and end_link= to pick the arm.")
            return RobotArm(
                load_urdf(path),
                base_link,
                end_link,
                robot=path.stem,
                arm=arm or "arm",
                frozen_joints=dict(frozen_joints or {}),
                limits=limits,
            )
    spec = robot_spec(name)
    arm = arm or next(iter(spec.arms))
    if arm not in spec.arms:
        raise RobotModelError(
            f"robot '{spec.name}' has no arm '{arm}'; valid arms are: {', '.join(spec.arms)}", argument="arm"
        )
    arm_spec = spec.arms[arm]
    urdf = load_urdf(spec.urdf_path())
    base, end = base_link or arm_spec.base_link, end_link or arm_spec.end_link
    known = base in urdf.links and end in urdf.links  # else the arm's own checks say what is wrong
    on_chain = {j.name for j in urdf.path_between(base, end) or []} if known else set()
    # the entry's frozen values and the other arms' held configurations, then the caller's
    frozen = {j: v for j, v in {**spec.frozen_joints, **held_joints(spec, urdf, arm)}.items() if j not in on_chain}
    frozen.update(frozen_joints or {})
    _torso(spec.torso, spec.name, frozen, on_chain, torso_height, f"{base} -> {end}")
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


def _torso(
    torso: TorsoSpec | None, robot: str, frozen: dict[str, float], on_chain: set[str], height: float | None, chain: str
) -> None:
    """Check ``torso_height`` against the entry's torso joint and freeze that joint there
    (default 0) unless it is a joint of the chain."""
    if torso is None:
        if height is not None:
            raise RobotModelError(
                f"torso_height={height} applies to robots with a torso joint in their entry; robot '{robot}' has "
                "none (freeze a joint with frozen_joints={'joint_name': value}).",
                argument="torso_height",
            )
        return
    if height is not None:
        lo, hi = torso.range
        if not lo <= height <= hi:
            raise RobotModelError(
                f"torso_height {height} m is outside {robot}'s {torso.joint} range [{lo}, {hi}].",
                argument="torso_height",
            )
        if torso.joint in frozen and frozen[torso.joint] != height:
            raise RobotModelError(
                f"torso_height={height} and frozen_joints['{torso.joint}']={frozen[torso.joint]} "
                "disagree; give the torso height once.",
                argument="torso_height",
            )
        if torso.joint in on_chain:
            raise RobotModelError(
                f"torso_height={height}: the torso joint is a joint of the chain {chain}, so it moves; "
                "drop torso_height.",
                argument="torso_height",
            )
    if torso.joint not in on_chain:
        frozen.setdefault(torso.joint, 0.0 if height is None else height)
