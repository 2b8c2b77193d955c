"""Certify a trajectory file: our ``trajectory_<variant>.npz`` / ``.csv``, or a csv of joint
values with a time column from another planner (MoveIt, cuRobo, CollisionIK, ...).

CSV: a header row ``time, <joint>, <joint>, ...`` naming every joint of the arm once, in any
order (the time column's header contains "time" or is "t"; seconds, increasing), then one row
per way point (rad); without a header, the columns are time and the arm's joints in the arm's
order. NPZ: ``times`` (M,), ``q`` (M, d) and ``joint_names`` (d,). Between way points the
trajectory is taken as linear in joint space (what an interpolating controller executes).

Scene (``--scene``): an experiment YAML (its ``scene.obstacles`` and ``robot.other_arm``,
``robot.torso_height``, ``robot.limits``), or a scene file with the keys ``obstacles``,
``other_arm``, ``torso_height``, ``limits`` (the same meaning).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from geodesic_transfer.certification.continuous import Certificate, certify_curve
from geodesic_transfer.certification.curves import PiecewiseCubic
from geodesic_transfer.certification.regions import build_regions
from geodesic_transfer.collision.other_arm import other_arm
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.config.scene import ObstacleConfig
from geodesic_transfer.config.strict import load_yaml, parse_dataclass
from geodesic_transfer.errors import ConfigFileError, ConfigurationError, GeodesicTransferError
from geodesic_transfer.robot.model import RobotArm
from geodesic_transfer.robot.registry import load_robot


@dataclass(frozen=True)
class SceneFile:
    obstacles: list[ObstacleConfig] = field(default_factory=list)
    other_arm: list[float] | None = None
    torso_height: float | None = None
    limits: dict[str, list[float]] = field(default_factory=dict)

    def validate(self, path: str) -> None:
        for i, value in enumerate(self.other_arm or []):
            if not math.isfinite(value):
                raise ConfigFileError(f"other_arm[{i}]: must be finite.")


def load_scene(path: str | Path | None) -> SceneFile:
    """The scene of ``path`` (see the module docstring); an empty scene for None."""
    if path is None:
        return SceneFile()
    data = load_yaml(path)
    if isinstance(data, dict) and "scene" in data:
        config = load_experiment(data)
        return SceneFile(
            list(config.scene.obstacles), config.robot.other_arm, config.robot.torso_height, dict(config.robot.limits)
        )
    try:
        return parse_dataclass(SceneFile, data)
    except ConfigFileError as error:
        raise ConfigFileError(f"scene '{path}': {error}") from None


def _is_time(name: str) -> bool:
    name = name.strip().lower()
    return "time" in name or name == "t"


def read_trajectory(
    path: str | Path, joint_names, other_joints=(), other_arm_hint: str = ""
) -> tuple[np.ndarray, np.ndarray]:
    """(times (M,) s, q (M, d) rad in the order of ``joint_names``) from a csv or npz file;
    ``other_arm_hint`` is added to the error when every unknown column is in ``other_joints``."""
    path = Path(path)
    joint_names = list(joint_names)
    d = len(joint_names)
    if not path.is_file():
        raise ConfigFileError(f"trajectory '{path}' is not a file.")
    if path.suffix.lower() == ".npz":
        with np.load(path, allow_pickle=False) as f:
            missing = [k for k in ("times", "q") if k not in f.files]
            if missing:
                raise ConfigFileError(
                    f"{path}: no array {', '.join(missing)}; an npz needs 'times' (M,) and 'q' (M, d)."
                )
            times, q = np.asarray(f["times"], dtype=np.float64), np.asarray(f["q"], dtype=np.float64)
            names = [str(n) for n in f["joint_names"]] if "joint_names" in f.files else joint_names
    else:
        rows = [r for r in csv.reader(io.StringIO(path.read_text())) if r and any(c.strip() for c in r)]
        if not rows:
            raise ConfigFileError(
                f"{path}: the file is empty; give a header 'time, <joint>, ...' and one row per way point."
            )
        header = None
        try:
            [float(c) for c in rows[0]]
        except ValueError:
            header, rows = [c.strip() for c in rows[0]], rows[1:]
        if header is not None:
            if not _is_time(header[0]):
                raise ConfigFileError(
                    f"{path}: the first column '{header[0]}' is not a time column (its header must contain 'time')."
                )
            names = header[1:]
        else:
            names = joint_names
        width = len(names) + 1
        values = []
        for k, row in enumerate(rows):
            if len(row) != width:
                raise ConfigFileError(
                    f"{path}: row {k + 1} has {len(row)} values, expected {width} (time and {len(names)} joints)."
                )
            try:
                values.append([float(c) for c in row])
            except ValueError:
                raise ConfigFileError(f"{path}: row {k + 1} holds a value that is not a number: {row}.") from None
        table = np.asarray(values, dtype=np.float64).reshape(-1, width)
        times, q = table[:, 0], table[:, 1:]
    unknown = [n for n in names if n not in joint_names]
    if unknown:
        raise ConfigFileError(
            f"{path}: unknown joint column(s) {', '.join(unknown)}; the arm's joints are {', '.join(joint_names)}"
            + (f" ({other_arm_hint})." if other_arm_hint and set(unknown) <= set(other_joints) else ".")
        )
    if len(names) != d or len(set(names)) != d:
        missing = [n for n in joint_names if n not in names]
        raise ConfigFileError(
            f"{path}: {len(names)} joint columns, the arm has {d} joints"
            + (f" (missing: {', '.join(missing)})" if missing else " (a joint is given twice)")
            + "; give one column per joint."
        )
    if q.ndim != 2 or q.shape[1] != d or len(times) != len(q):
        raise ConfigFileError(f"{path}: expected times (M,) and q (M, {d}); got {times.shape} and {q.shape}.")
    bad = np.argwhere(~np.isfinite(np.column_stack([times, q])))
    if len(bad):
        point, col = (int(x) for x in bad[0])
        what = "time" if col == 0 else names[col - 1]
        raise ConfigFileError(f"{path}: way point {point} has a non-finite {what} (NaN or inf); give finite values.")
    order = [names.index(n) for n in joint_names]
    return times, q[:, order]


def certify_trajectory(
    path, robot: str = "armar6", arm_side: str = "right", scene=None, geometry: str = "capsule"
) -> tuple[Certificate, RobotArm]:
    """Read, then certify a trajectory file (:func:`certify_curve`); returns (certificate, arm)."""
    scene = load_scene(scene)
    limits = {k: (v[0], v[1]) for k, v in scene.limits.items()}
    arm = load_robot(robot, arm_side, limits=limits or None, torso_height=scene.torso_height)
    try:
        other = other_arm(arm)
        hint = (other.joint_names, f"they are the {other.arm} arm's: pass --arm {other.arm}")
    except GeodesicTransferError:
        hint = ((), "")
    times, q = read_trajectory(path, arm.joint_names, *hint)
    try:
        curve = PiecewiseCubic.from_samples(times, q)
    except ConfigurationError as error:
        raise ConfigFileError(f"{path}: {error}") from None
    model = load_collision_model(robot=arm.robot)
    regions = build_regions(arm, model, [o.to_mapping() for o in scene.obstacles], scene.other_arm, geometry=geometry)
    margin = float(model.sampling.get("margin_m", 0.05))
    return certify_curve(
        curve, regions, arm.lower.numpy(), arm.upper.numpy(), arm.joint_names, times, margin=margin
    ), arm
