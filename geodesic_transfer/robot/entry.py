"""A robot entry: everything the software needs to know about a robot beyond its URDF, as data.

One YAML file per robot (the shipped ones in ``geodesic_transfer/resources/robots/``; any other
loads by its path)::

    name: g1
    description: "Unitree G1 humanoid, 7-DoF arms"
    licence: "BSD-3-Clause"
    urdf:                       # the URDF: a file of an installed Python distribution ...
      package: example-robot-data
      file: robots/g1_description/urdf/g1_29dof_rev_1_0.urdf
      extra: robots             # the optional extra of geodesic-transfer that installs it
    # urdf: {path: my_robot.urdf}   # ... or a file, relative to this entry
    frozen_joints: {waist_yaw_joint: 0.0}   # values of movable joints outside the arms (default 0)
    torso: {joint: torso_joint, range: [-0.365, 0.0]}  # a prismatic torso height, if any
    collision: g1_collision.json  # the collision model (`geodesic-transfer fit-collision`), if any
    collision_from_visual: [right_rubber_hand]  # links fitted from their visual meshes
    fit: {box_factor: 0.9, links: {torso_link: {max_boxes: 12, split_gain: 0.99}}}  # shape rules
    time_to_full_speed: 0.5     # s: default acceleration limits v_max / this (timing)
    arms:
      right:
        base_link: torso_link
        end_link: right_rubber_hand
        shoulder_link: right_shoulder_roll_link   # anchor of the arm-length scaling
        limits: {right_wrist_yaw_joint: [-pi, pi]}  # for continuous joints, or to narrow
        held: [0.0, ...]        # this arm's configuration while the other arm moves
        hand_alignment: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]  # robot hand frame -> MMM TCP frame

Numbers may be written ``pi``, ``-pi``, ``pi/2`` or ``-pi/2``. :func:`parse_robot_entry` checks
every field and raises :class:`~geodesic_transfer.errors.RobotModelError` naming it;
:func:`load_robot_entry` reads a file.
"""

from __future__ import annotations

import importlib.metadata
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from geodesic_transfer.errors import RobotModelError
from geodesic_transfer.resources import data_file

ENTRY_KEYS = (
    "name",
    "description",
    "licence",
    "urdf",
    "frozen_joints",
    "torso",
    "collision",
    "collision_from_visual",
    "fit",
    "time_to_full_speed",
    "arms",
)
FIT_KEYS = ("box_factor", "max_boxes", "split_gain", "links")
FIT_LINK_KEYS = ("max_boxes", "split_gain")
ARM_KEYS = ("base_link", "end_link", "shoulder_link", "limits", "held", "hand_alignment")
_PI = re.compile(r"^\s*(-?)\s*pi\s*(?:/\s*(\d+(?:\.\d*)?))?\s*$")


@dataclass(frozen=True)
class UrdfSource:
    """Where a robot's URDF is: ``file`` of the installed distribution ``package`` (with the
    optional ``extra`` of geodesic-transfer or the ``install`` line that brings it), or a
    ``path`` on disk."""

    package: str | None = None
    file: str | None = None
    extra: str | None = None
    install: str | None = None
    path: Path | None = None

    def locate(self) -> Path:
        if self.path is not None:
            if not self.path.is_file():
                raise RobotModelError(f"URDF file '{self.path}' does not exist.")
            return self.path
        assert self.package is not None and self.file is not None  # checked when parsed
        how = self.install or (
            f"pip install 'geodesic-transfer[{self.extra}]'" if self.extra else f"pip install {self.package}"
        )
        try:
            dist = importlib.metadata.distribution(self.package)
        except importlib.metadata.PackageNotFoundError as error:
            where = (
                f"the optional extra [{self.extra}] (the package '{self.package}')"
                if self.extra
                else (f"the package '{self.package}'")
            )
            raise RobotModelError(f"this robot's URDF comes with {where}: {how}") from error
        for f in dist.files or []:
            if str(f).endswith(self.file):
                return Path(str(dist.locate_file(f)))
        raise RobotModelError(f"'{self.file}' not found in the installed package '{self.package}'.")


@dataclass(frozen=True)
class ArmSpec:
    """One arm of a robot entry."""

    base_link: str
    end_link: str
    shoulder_link: str
    default_limits: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    held: tuple[float, ...] | None = None  # this arm's configuration while the other one moves
    hand_alignment: tuple[tuple[float, ...], ...] | None = None  # C (3, 3); None: identity


@dataclass(frozen=True)
class TorsoSpec:
    """A prismatic torso joint outside the arms: its name and range (m)."""

    joint: str
    range: tuple[float, float]


@dataclass(frozen=True)
class FitSpec:
    """How ``fit-collision`` shapes a static link (:mod:`geodesic_transfer.collision_fitting.fitting`):
    a box where its volume is at most ``box_factor`` x the capsule's, a compound of at most
    ``max_boxes`` boxes where that is at most ``box_factor`` x the better single shape, each
    split of the compound lowering the total volume to at most ``split_gain`` x."""

    box_factor: float = 0.8
    max_boxes: int = 3
    split_gain: float = 0.85
    links: Mapping[str, tuple[int, float]] = field(default_factory=dict)  # link -> (max_boxes, split_gain)


@dataclass(frozen=True)
class RobotSpec:
    """A robot entry (module docstring)."""

    name: str
    description: str
    arms: Mapping[str, ArmSpec]
    urdf: UrdfSource
    licence: str = ""
    frozen_joints: Mapping[str, float] = field(default_factory=dict)
    torso: TorsoSpec | None = None
    collision: str | None = None
    collision_from_visual: tuple[str, ...] = ()
    fit: FitSpec = field(default_factory=FitSpec)
    time_to_full_speed: float | None = None  # s: default acceleration limit v_max / this
    source: Path | None = None  # the entry file

    def urdf_path(self) -> Path:
        return self.urdf.locate()

    def collision_path(self) -> Path | None:
        """The collision model file: a shipped data file of that name, else a path relative
        to the entry file; None for a robot without one."""
        if self.collision is None:
            return None
        shipped = data_file(self.collision)
        if shipped.is_file() or self.source is None:
            return shipped
        path = Path(self.collision)
        return path if path.is_absolute() else self.source.parent / path


def _fail(where: str, key: str, message: str) -> RobotModelError:
    return RobotModelError(f"{where}: {key}: {message}")


def _number(where: str, key: str, value: Any) -> float:
    if isinstance(value, str):
        m = _PI.match(value)
        if m:
            v = math.pi / (float(m.group(2)) if m.group(2) else 1.0)
            return -v if m.group(1) else v
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _fail(where, key, f"must be a finite number (or pi, -pi, pi/2, ...), got {value!r}")
    return float(value)


def _string(where: str, key: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise _fail(where, key, f"must be a non-empty string, got {value!r}")
    return value


def _mapping(where: str, key: str, value: Any, allowed: tuple[str, ...] | None = None) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise _fail(where, key, f"must be a mapping, got {type(value).__name__}")
    if allowed is not None:
        unknown = [k for k in value if k not in allowed]
        if unknown:
            raise _fail(where, f"{key}.{unknown[0]}", f"unknown key; allowed keys are: {', '.join(allowed)}")
    return value


def _pair(where: str, key: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise _fail(where, key, f"must be [lower, upper], got {value!r}")
    lo, hi = _number(where, f"{key}[0]", value[0]), _number(where, f"{key}[1]", value[1])
    if not lo < hi:
        raise _fail(where, key, f"needs lower < upper, got [{lo}, {hi}]")
    return lo, hi


def _arm(where: str, key: str, value: Any) -> ArmSpec:
    spec = _mapping(where, key, value, ARM_KEYS)
    for k in ("base_link", "end_link", "shoulder_link"):
        if k not in spec:
            raise _fail(where, f"{key}.{k}", "is missing (an arm needs base_link, end_link and shoulder_link)")
    limits = {
        _string(where, f"{key}.limits", j): _pair(where, f"{key}.limits.{j}", v)
        for j, v in _mapping(where, f"{key}.limits", spec.get("limits")).items()
    }
    held = spec.get("held")
    if held is not None:
        if not isinstance(held, list) or not held:
            raise _fail(where, f"{key}.held", f"must be a list of joint values (rad or m), got {held!r}")
        held = tuple(_number(where, f"{key}.held[{i}]", v) for i, v in enumerate(held))
    align = spec.get("hand_alignment")
    if align is not None:
        if (
            not isinstance(align, list)
            or len(align) != 3
            or not all(isinstance(r, list) and len(r) == 3 for r in align)
        ):
            raise _fail(where, f"{key}.hand_alignment", "must be a 3x3 list of rows (a rotation)")
        rows = tuple(
            tuple(_number(where, f"{key}.hand_alignment[{i}][{j}]", v) for j, v in enumerate(r))
            for i, r in enumerate(align)
        )
        gram = [[sum(rows[k][i] * rows[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
        det = (
            rows[0][0] * (rows[1][1] * rows[2][2] - rows[1][2] * rows[2][1])
            - rows[0][1] * (rows[1][0] * rows[2][2] - rows[1][2] * rows[2][0])
            + rows[0][2] * (rows[1][0] * rows[2][1] - rows[1][1] * rows[2][0])
        )
        if any(abs(gram[i][j] - (i == j)) > 1e-6 for i in range(3) for j in range(3)) or det <= 0:
            raise _fail(where, f"{key}.hand_alignment", "must be a proper rotation (R^T R = I within 1e-6, det +1)")
        align = rows
    return ArmSpec(
        _string(where, f"{key}.base_link", spec["base_link"]),
        _string(where, f"{key}.end_link", spec["end_link"]),
        _string(where, f"{key}.shoulder_link", spec["shoulder_link"]),
        limits,
        held,
        align,
    )


def _split_rules(where: str, key: str, rules: dict, default: tuple[int, float]) -> tuple[int, float]:
    """(max_boxes, split_gain) of a ``fit`` mapping, ``default`` where not given."""
    max_boxes = rules.get("max_boxes", default[0])
    gain = _number(where, f"{key}.split_gain", rules.get("split_gain", default[1]))
    if isinstance(max_boxes, bool) or not isinstance(max_boxes, int) or max_boxes < 1:
        raise _fail(where, f"{key}.max_boxes", f"must be an integer >= 1, got {max_boxes!r}")
    if not 0 < gain < 1:
        raise _fail(where, f"{key}.split_gain", f"must be in (0, 1) (a volume ratio per split), got {gain}")
    return max_boxes, gain


def parse_robot_entry(data: Any, where: str = "<robot entry>", source: Path | None = None) -> RobotSpec:
    """Validate a decoded robot entry (module docstring); ``source`` is its file, against which
    relative paths are resolved."""
    entry = _mapping(where, "<root>", data, ENTRY_KEYS)
    if not entry:
        raise _fail(where, "<root>", "is empty; a robot entry needs name, urdf and arms")
    for k in ("name", "urdf", "arms"):
        if k not in entry:
            raise _fail(where, k, "is missing (a robot entry needs name, urdf and arms)")
    name = _string(where, "name", entry["name"])
    urdf = _mapping(where, "urdf", entry["urdf"], ("package", "file", "extra", "install", "path"))
    if "path" in urdf:
        if "package" in urdf or "file" in urdf:
            raise _fail(where, "urdf", "give either path, or package and file")
        path = Path(_string(where, "urdf.path", urdf["path"]))
        if not path.is_absolute() and source is not None:
            path = source.parent / path
        source_spec = UrdfSource(path=path)
    else:
        if "package" not in urdf or "file" not in urdf:
            raise _fail(where, "urdf", "needs path (a file), or package and file (a file of an installed package)")
        source_spec = UrdfSource(
            _string(where, "urdf.package", urdf["package"]),
            _string(where, "urdf.file", urdf["file"]),
            None if urdf.get("extra") is None else _string(where, "urdf.extra", urdf["extra"]),
            None if urdf.get("install") is None else _string(where, "urdf.install", urdf["install"]),
        )
    arms_raw = _mapping(where, "arms", entry["arms"])
    if not arms_raw:
        raise _fail(where, "arms", "give at least one arm")
    for side in arms_raw:
        if side not in ("right", "left", "arm"):
            raise _fail(where, f"arms.{side}", "an arm is named right, left or (for a single arm) arm")
    if "arm" in arms_raw and len(arms_raw) > 1:
        raise _fail(where, "arms", "a robot with an arm named 'arm' has only that one")
    arms = {side: _arm(where, f"arms.{side}", v) for side, v in arms_raw.items()}
    frozen = {
        _string(where, "frozen_joints", j): _number(where, f"frozen_joints.{j}", v)
        for j, v in _mapping(where, "frozen_joints", entry.get("frozen_joints")).items()
    }
    torso = None
    if entry.get("torso") is not None:
        t = _mapping(where, "torso", entry["torso"], ("joint", "range"))
        if "joint" not in t or "range" not in t:
            raise _fail(where, "torso", "needs joint and range")
        torso = TorsoSpec(_string(where, "torso.joint", t["joint"]), _pair(where, "torso.range", t["range"]))
    full_speed = None
    if entry.get("time_to_full_speed") is not None:
        full_speed = _number(where, "time_to_full_speed", entry["time_to_full_speed"])
        if full_speed <= 0:
            raise _fail(where, "time_to_full_speed", f"must be > 0 (s), got {full_speed}")
    fit = _mapping(where, "fit", entry.get("fit"), FIT_KEYS)
    fit_spec = FitSpec()
    if fit:
        box_factor = _number(where, "fit.box_factor", fit.get("box_factor", fit_spec.box_factor))
        if not box_factor > 0:
            raise _fail(where, "fit.box_factor", f"must be > 0 (a volume ratio), got {box_factor}")
        max_boxes, gain = _split_rules(where, "fit", fit, (fit_spec.max_boxes, fit_spec.split_gain))
        links = {
            _string(where, "fit.links", link): _split_rules(
                where,
                f"fit.links.{link}",
                _mapping(where, f"fit.links.{link}", rules, FIT_LINK_KEYS),
                (max_boxes, gain),
            )
            for link, rules in _mapping(where, "fit.links", fit.get("links")).items()
        }
        fit_spec = FitSpec(box_factor, max_boxes, gain, links)
    visual = entry.get("collision_from_visual") or []
    if not isinstance(visual, list):
        raise _fail(where, "collision_from_visual", f"must be a list of link names, got {visual!r}")
    return RobotSpec(
        name,
        _string(where, "description", entry.get("description", name)),
        arms,
        source_spec,
        licence=str(entry.get("licence", "")),
        frozen_joints=frozen,
        torso=torso,
        collision=None if entry.get("collision") is None else _string(where, "collision", entry["collision"]),
        collision_from_visual=tuple(_string(where, f"collision_from_visual[{i}]", v) for i, v in enumerate(visual)),
        fit=fit_spec,
        time_to_full_speed=full_speed,
        source=source,
    )


def load_robot_entry(path: str | Path) -> RobotSpec:
    """Read and validate a robot entry file (YAML)."""
    path = Path(path)
    if not path.is_file():
        raise RobotModelError(f"robot entry '{path}' does not exist.")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        at = f" at line {mark.line + 1} column {mark.column + 1}" if mark is not None else ""
        raise RobotModelError(f"{path}: malformed YAML{at}: {getattr(error, 'problem', error)}") from None
    return parse_robot_entry(data, str(path), path)


__all__ = ["ArmSpec", "FitSpec", "RobotSpec", "TorsoSpec", "UrdfSource", "load_robot_entry", "parse_robot_entry"]
