"""The experiment configuration: robot, scene, variants, solver, evaluation (plain YAML).

A scene is either one geodesic between ``start`` and ``goal`` (each a joint vector or a hand
position solved by IK) or a ``motion`` file transferred segment by segment. Obstacles are
given in the robot's WORLD frame (URDF root link 'world'; ARMAR-6 faces +x).

Example (the shipped ``table`` config, without its ``paper`` numbers)::

    name: table
    robot: {name: armar6, arm: right}
    scene:
      start: {joints: [0.642, 0.286, -0.085, 0.157, 0.095, -0.617, 0.542, -1.295]}
      goal: {joints: [1.296, 1.529, -0.14, -0.353, 1.873, -0.12, 0.333, 0.836]}
      duration: 2.0
      obstacles:
        - {type: box, center: [0.7, -0.1, 0.8], size: [0.3, 0.8, 0.04]}
    variants:
      kinetic: {metric: kinetic}
      exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
      inv: {metric: barrier, barrier: inv, sigma: 1.0}
      collision_ik: {metric: collision_ik}

An end point may instead be a hand position in the world, solved by IK from the neutral
pose (the goal from the start): ``goal: {hand: [0.62, -0.25, 1.02]}``.

The sections are in :mod:`~geodesic_transfer.config.scene` and
:mod:`~geodesic_transfer.config.variants`; loading a file or a mapping (barrier defaults, the
data directory, ``--set`` overrides) is :mod:`geodesic_transfer.config.loading`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from geodesic_transfer.config.checks import require
from geodesic_transfer.config.scene import SceneConfig
from geodesic_transfer.config.variants import VariantConfig
from geodesic_transfer.errors import ConfigFileError, RobotModelError
from geodesic_transfer.evaluation.scores import SCORE_KEYS
from geodesic_transfer.robot.registry import ROBOTS, has_collision_model, register_robot

#: robots with a self-collision and obstacle model (their entry names a collision file)
ENTRY_SUFFIXES = (".yaml", ".yml")


def robot_name(given: str) -> str:
    """The registry name of a config's ``robot.name``: a known robot as it is, or the path of a
    robot entry file (``.yaml``, absolute or relative to the working directory), which is
    registered under its own name."""
    if given in ROBOTS or Path(given).suffix.lower() not in ENTRY_SUFFIXES:
        return given
    try:
        return register_robot(given)
    except RobotModelError as error:
        raise ConfigFileError(f"robot.name: {error}") from None


def _with_collision() -> str:
    return ", ".join(name for name in ROBOTS if has_collision_model(name))


@dataclass(frozen=True)
class RobotConfig:
    name: str = "armar6"
    # 'arm': a robot with a single arm; 'both': ARMAR-6's two arms as one 16-joint geodesic
    arm: Literal["right", "left", "arm", "both"] = "right"
    torso_height: float | None = None  # the entry's torso joint (ARMAR-6's torso_joint, m); not given: 0
    limits: dict[str, list[float]] = field(default_factory=dict)
    other_arm: list[float] | None = None  # configuration of the arm that does not move (rad)
    # limits of the executable trajectory (timing/limits.py gives the defaults and their source)
    acceleration_limits: float | list[float] | None = None  # rad/s^2, one for all or one per joint
    effort_limits: Literal["urdf", "ignore"] = "urdf"  # URDF <limit effort>, or torques left free
    gravity: list[float] = field(default_factory=lambda: [0.0, 0.0, -9.81])  # m/s^2, URDF root frame

    def validate(self, path: str) -> None:
        given = self.acceleration_limits
        for i, value in enumerate([given] if isinstance(given, float) else given or []):
            require(
                math.isfinite(value) and value > 0,
                f"{path}.acceleration_limits" + ("" if isinstance(given, float) else f"[{i}]"),
                f"must be finite and > 0 (rad/s^2), got {value}.",
            )
        require(
            len(self.gravity) == 3 and all(math.isfinite(v) for v in self.gravity),
            f"{path}.gravity",
            f"must be 3 finite numbers (m/s^2, URDF root frame), got {self.gravity}.",
        )
        if self.torso_height is not None:
            require(math.isfinite(self.torso_height), f"{path}.torso_height", "must be a finite number (m).")
            spec = ROBOTS.get(robot_name(self.name))
            require(
                spec is None or spec.torso is not None,
                f"{path}.torso_height",
                f"applies to robots with a torso joint (ARMAR-6); robot '{self.name}' has none, remove it.",
            )
        for i, value in enumerate(self.other_arm or []):
            require(math.isfinite(value), f"{path}.other_arm[{i}]", "must be finite.")
        for joint, pair in self.limits.items():
            require(
                len(pair) == 2 and all(math.isfinite(v) for v in pair) and pair[0] < pair[1],
                f"{path}.limits.{joint}",
                f"must be two finite numbers [lower, upper] with lower < upper, got {pair}.",
            )


@dataclass(frozen=True)
class SolverConfig:
    num_control_points: int = 6
    num_samples: int = 32
    max_iterations: int = 150
    refinements: int = 2
    starts: int = 1  # initial guesses per geodesic, solved as one batch; the best is kept

    def validate(self, path: str) -> None:
        for key in ("num_control_points", "num_samples", "max_iterations", "starts"):
            require(getattr(self, key) >= 1, f"{path}.{key}", "must be >= 1.")
        require(self.refinements >= 0, f"{path}.refinements", "must be >= 0.")


@dataclass(frozen=True)
class EvaluationConfig:
    mesh_check: bool = True
    mesh_check_stride: int = 5  # check every n-th sample on the meshes (coal is slow)

    def validate(self, path: str) -> None:
        require(self.mesh_check_stride >= 1, f"{path}.mesh_check_stride", "must be >= 1.")


@dataclass(frozen=True)
class RetargetConfig:
    """How a motion's key poses become key configurations (the IK): ``orientation`` also
    matches the human hand's orientation (through the palm correspondence of
    :mod:`geodesic_transfer.retarget.keyposes`), weighted by ``orientation_weight`` (m per rad);
    ``joint_margin`` (rad) keeps the keys inside the joint limits; ``nearness_regularization``
    (kg m^2) pulls each key towards the previous one (:class:`~geodesic_transfer.retarget.ik.IKSettings`)."""

    orientation: bool = False
    orientation_weight: float = 0.1
    joint_margin: float = 0.02
    nearness_regularization: float = 0.01  # chosen by `benchmark --keys` (docs/bench_keys.json)

    def validate(self, path: str) -> None:
        for key in ("orientation_weight", "joint_margin", "nearness_regularization"):
            value = getattr(self, key)
            require(math.isfinite(value) and value >= 0, f"{path}.{key}", f"must be a finite number >= 0, got {value}.")
        require(
            self.orientation or self.orientation_weight == RetargetConfig.orientation_weight,
            f"{path}.orientation_weight",
            "applies with orientation: true only; set it or remove orientation_weight.",
        )


@dataclass(frozen=True)
class CertifyConfig:
    """Continuous certification of each strict variant's geodesics (geodesic_transfer.certification),
    in addition to the solver's sample check; ``geometry``: capsule (the model) or mesh (coal)."""

    geometry: Literal["capsule", "mesh"] = "capsule"


@dataclass(frozen=True)
class ExperimentConfig:
    name: str
    scene: SceneConfig
    variants: dict[str, VariantConfig]
    robot: RobotConfig = field(default_factory=RobotConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    retarget: RetargetConfig = field(default_factory=RetargetConfig)  # a motion's key poses -> IK
    certify: CertifyConfig | None = None  # continuous certification (None: the sample check only)
    data_dir: str | None = None
    timing: Literal["human", "limits", "both"] = "both"  # which timed trajectories to write (timing/)
    paper: dict[str, dict[str, float | None]] = field(default_factory=dict)  # published numbers

    def _validate_both(self) -> None:
        """``robot.arm: both``: one geodesic of both ARMAR-6 arms between joint vectors of 16
        values (the right arm's 8, then the left arm's; a motion of both arms is ``transfer
        --arm both``)."""
        require(
            has_collision_model(robot_name(self.robot.name)),
            "robot.arm",
            "'both' is ARMAR-6's two arms; use robot.name armar6.",
        )
        require(self.scene.motion is None, "scene.motion", "with robot.arm 'both' use `transfer MOTION --arm both`.")
        require(self.robot.other_arm is None, "robot.other_arm", "with robot.arm 'both' both arms move; remove it.")
        for end in ("start", "goal"):
            point = getattr(self.scene, end)
            require(
                point is not None and point.joints is not None and len(point.joints) == 16,
                f"scene.{end}.joints",
                "with robot.arm 'both' give 16 joint values (rad): the right arm's 8, then the left arm's.",
            )
        for name, variant in self.variants.items():
            require(variant.metric != "collision_ik", f"variants.{name}", "CollisionIK tracks one hand; remove it.")

    def validate(self, path: str) -> None:
        require(bool(self.variants), "variants", "give at least one variant.")
        if self.robot.arm == "both":
            self._validate_both()
        motion = self.scene.motion
        if motion is not None and self.robot.arm != "arm":
            require(
                motion.arm == self.robot.arm,
                "robot.arm",
                f"is '{self.robot.arm}' but scene.motion.arm is '{motion.arm}'; give both the same arm "
                "(robot.arm defaults to 'right').",
            )
        require(
            motion is not None or self.retarget == RetargetConfig(),
            "retarget",
            "applies to a motion scene only (scene.motion); remove it for a start and goal.",
        )
        for name in self.variants:
            require(
                name.replace("_", "").isalnum(), f"variants.{name}", "variant names use letters, digits and '_' only."
            )
        names = list(self.variants)
        for i, (name, variant) in enumerate(self.variants.items()):
            source = variant.initial_guess
            if source is None:
                continue
            where = f"variants.{name}.initial_guess"
            require(variant.metric != "collision_ik", where, "CollisionIK solves no geodesics; remove initial_guess.")
            require(
                source in names[:i],
                where,
                f"'{source}' is not a variant listed before '{name}' (variants run in the order given: "
                f"{', '.join(names)}); name an earlier one, or move it up.",
            )
            require(
                self.variants[source].metric != "collision_ik",
                where,
                f"'{source}' is CollisionIK, which solves no geodesics; name a geodesic variant.",
            )

        name = robot_name(self.robot.name)
        require(
            name in ROBOTS,
            "robot.name",
            f"unknown robot '{name}'; known robots are {', '.join(ROBOTS)}, or give the path of a robot entry "
            "(.yaml; another URDF arm loads from Python: load_robot('robot.urdf', base_link=..., end_link=...)).",
        )
        require(
            self.robot.other_arm is None or has_collision_model(name),
            "robot.other_arm",
            f"robot '{name}' has no collision model (robots with one: {_with_collision()}), so "
            "a held other arm would be neither avoided nor scored; remove it.",
        )
        require(
            not self.scene.obstacles or has_collision_model(name),
            "scene.obstacles",
            f"robot '{name}' has no collision model (robots with one: {_with_collision()}), so obstacles would be "
            "neither avoided nor scored; remove them or use such a robot.",
        )

        # (the variant names under a score are not checked: a config trimmed to fewer variants,
        # e.g. by `transfer --variants`, keeps the paper's numbers of the others)
        for key in self.paper:
            require(key in SCORE_KEYS, f"paper.{key}", f"is not a score; scores are: {', '.join(SCORE_KEYS)}.")

    @property
    def initial_guesses(self) -> dict[str, str]:
        """Variant -> the variant it continues from (``initial_guess``), for those that do."""
        return {v: c.initial_guess for v, c in self.variants.items() if c.initial_guess is not None}

    @property
    def motion_path(self) -> Path | None:
        """The motion file (None without a motion): ``scene.motion.file`` if absolute, else
        relative to ``data_dir`` (resolved by :func:`~geodesic_transfer.config.loading.with_data_dir`
        when the config loads)."""
        if self.scene.motion is None:
            return None
        file = Path(self.scene.motion.file)
        if file.is_absolute():
            return file
        if self.data_dir is None:
            raise ConfigFileError(
                f"scene.motion.file: '{file}' is relative, and no data directory was resolved; load the "
                "config with load_experiment (or call with_data_dir) first."
            )
        return Path(self.data_dir) / file

    def existing_motion_path(self) -> Path:
        """:attr:`motion_path`, refused (bad input) when it is not a file."""
        path, motion = self.motion_path, self.scene.motion
        assert path is not None and motion is not None, "a scene without a motion has no motion file"
        if not path.is_file():
            raise ConfigFileError(
                f"scene.motion.file: '{motion.file}' not found (searched {path}; data "
                f"directory {self.data_dir}). Set data_dir in the config "
                "or pass --data-dir pointing at your KIT download."
            )
        return path


def continuation_sources(initial_guesses: dict[str, str], name: str) -> list[str]:
    """The variants that ``name`` continues from, nearest first: its ``initial_guess``, that
    one's, ... (``initial_guesses`` as :attr:`ExperimentConfig.initial_guesses`)."""
    sources = []
    while name in initial_guesses:
        name = initial_guesses[name]
        sources.append(name)
    return sources
