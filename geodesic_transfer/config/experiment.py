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
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields, replace
from pathlib import Path
from typing import Literal

from geodesic_transfer.collision.obstacles import obstacle_from_config
from geodesic_transfer.config.data_dir import default_data_dir, no_data_dir_message
from geodesic_transfer.config.overrides import apply_overrides
from geodesic_transfer.config.strict import load_yaml, parse_dataclass
from geodesic_transfer.errors import CollisionModelError, ConfigFileError, MetricError
from geodesic_transfer.evaluation.scores import SCORE_KEYS
from geodesic_transfer.metrics.barriers import BARRIER_KINDS, make_barrier
from geodesic_transfer.resources import config_file, shipped_config
from geodesic_transfer.robot.registry import ROBOTS

COLLISION_MODELS = ("armar6",)  # robots with a self-collision and obstacle model (collision/)


def _require(condition: bool, path: str, message: str) -> None:
    if not condition:
        raise ConfigFileError(f"{path}: {message}")


@dataclass(frozen=True)
class RobotConfig:
    name: str = "armar6"
    arm: Literal["right", "left", "arm"] = "right"  # 'arm': a robot with a single arm
    torso_height: float | None = None  # ARMAR-6's torso_joint (m); not given: 0
    limits: dict[str, list[float]] = field(default_factory=dict)
    other_arm: list[float] | None = None  # configuration of the arm that does not move (rad)
    # limits of the executable trajectory (timing/limits.py gives the defaults and their source)
    acceleration_limits: float | list[float] | None = None  # rad/s^2, one for all or one per joint
    effort_limits: Literal["urdf", "ignore"] = "urdf"  # URDF <limit effort>, or torques left free
    gravity: list[float] = field(default_factory=lambda: [0.0, 0.0, -9.81])  # m/s^2, URDF root frame

    def validate(self, path: str) -> None:
        given = self.acceleration_limits
        for i, value in enumerate([given] if isinstance(given, float) else given or []):
            _require(
                math.isfinite(value) and value > 0,
                f"{path}.acceleration_limits" + ("" if isinstance(given, float) else f"[{i}]"),
                f"must be finite and > 0 (rad/s^2), got {value}.",
            )
        _require(
            len(self.gravity) == 3 and all(math.isfinite(v) for v in self.gravity),
            f"{path}.gravity",
            f"must be 3 finite numbers (m/s^2, URDF root frame), got {self.gravity}.",
        )
        if self.torso_height is not None:
            _require(math.isfinite(self.torso_height), f"{path}.torso_height", "must be a finite number (m).")
            _require(
                self.name == "armar6",
                f"{path}.torso_height",
                f"applies to ARMAR-6 only (its prismatic torso joint); robot '{self.name}' has none, remove it.",
            )
        for i, value in enumerate(self.other_arm or []):
            _require(math.isfinite(value), f"{path}.other_arm[{i}]", "must be finite.")
        for joint, pair in self.limits.items():
            _require(
                len(pair) == 2 and all(math.isfinite(v) for v in pair) and pair[0] < pair[1],
                f"{path}.limits.{joint}",
                f"must be two finite numbers [lower, upper] with lower < upper, got {pair}.",
            )


@dataclass(frozen=True)
class EndPoint:
    joints: list[float] | None = None  # rad, in the arm's joint order
    hand: list[float] | None = None  # m, world frame, solved by IK

    def validate(self, path: str) -> None:
        _require(
            (self.joints is None) != (self.hand is None),
            path,
            "give exactly one of 'joints' (rad) or 'hand' (world position, m).",
        )
        if self.hand is not None:
            _require(len(self.hand) == 3, f"{path}.hand", "must be 3 numbers [x, y, z] in m.")
        for key in ("joints", "hand"):
            for i, value in enumerate(getattr(self, key) or []):
                _require(math.isfinite(value), f"{path}.{key}[{i}]", "must be a finite number.")


@dataclass(frozen=True)
class ObstacleConfig:
    type: Literal["box", "sphere", "capsule"]
    center: list[float] | None = None
    size: list[float] | None = None
    radius: float | None = None
    a: list[float] | None = None
    b: list[float] | None = None
    rpy: list[float] | None = None  # box orientation (roll, pitch, yaw) in the world, rad
    name: str | None = None

    def to_mapping(self) -> dict:
        """The obstacle as the mapping the collision module parses (unset fields left out)."""
        return {k: v for k, v in vars(self).items() if v is not None}

    def validate(self, path: str) -> None:
        """The obstacle parser's own checks (fields per type, positive sizes, rotations)."""

        try:
            obstacle_from_config(self.to_mapping(), path)
        except CollisionModelError as error:
            raise ConfigFileError(str(error)) from None


@dataclass(frozen=True)
class MotionConfig:
    file: str  # relative to data_dir (or absolute)
    arm: Literal["right", "left"] = "right"
    tolerance: float = 0.15  # segmentation tolerance
    distance: Literal["joint", "riemannian"] = "joint"
    method: Literal["riemannian", "euclidean"] = "riemannian"
    start_frame: int = 0
    end_frame: int | None = None
    repair_nan: bool = False  # interpolate a few NaN frames of the recording (load_motion)

    def validate(self, path: str) -> None:
        _require(
            math.isfinite(self.tolerance) and self.tolerance > 0, f"{path}.tolerance", "must be a finite number > 0."
        )
        _require(self.start_frame >= 0, f"{path}.start_frame", "must be >= 0.")
        if self.end_frame is not None:
            _require(
                self.end_frame > self.start_frame,
                f"{path}.end_frame",
                f"must be > start_frame ({self.start_frame}); the frames [start_frame, end_frame) are used.",
            )


@dataclass(frozen=True)
class SceneConfig:
    start: EndPoint | None = None
    goal: EndPoint | None = None
    motion: MotionConfig | None = None
    duration: float = 2.0  # s, of a single geodesic scene
    obstacles: list[ObstacleConfig] = field(default_factory=list)

    def validate(self, path: str) -> None:
        single = self.start is not None or self.goal is not None
        _require(
            single != (self.motion is not None),
            path,
            "give either 'start' and 'goal' (one geodesic) or 'motion' (a transfer).",
        )
        if single:
            _require(
                self.start is not None and self.goal is not None,
                path,
                "a single-geodesic scene needs both 'start' and 'goal'.",
            )
        _require(
            math.isfinite(self.duration) and self.duration > 0, f"{path}.duration", "must be a finite number > 0 s."
        )


@dataclass(frozen=True)
class TermConfig:
    """Barrier parameters of one region kind, overriding the variant's."""

    sigma: float | None = None
    lam: float | None = None
    n: int | None = None
    d0: float | None = None
    enabled: bool = True


def _barrier_params() -> dict[str, tuple[str, ...]]:
    """The config parameters of each barrier kind: its fields, less the solver's floor."""

    return {k: tuple(f.name for f in fields(cls) if f.name != "floor") for k, cls in BARRIER_KINDS.items()}


BARRIER_PARAMS = _barrier_params()
_TERMS = ("joint_limits", "self_collision", "obstacles")  # the region kinds of a barrier variant


@dataclass(frozen=True)
class VariantConfig:
    metric: Literal["kinetic", "barrier", "collision_ik"] = "barrier"
    barrier: Literal["exp", "log", "inv", "inv_pow", "compact"] | None = None
    sigma: float = 1.0
    lam: float | None = None
    n: int | None = None
    d0: float | None = None
    form: Literal["rank_one", "isotropic", "pullback"] = "rank_one"
    direction: Literal["pinv", "gradient"] = "pinv"
    damping: float = 1e-4  # mu (m) of the pinv direction J^T (J J^T + mu^2 I)^-1 n
    # kinetic: every term b(d) u u^T / (u^T M^-1 u), a dimensionless barrier relative to M
    scale: Literal["none", "kinetic"] = "none"
    # softmin: one term per region set at the smooth minimum of its distances (temperature m)
    aggregation: Literal["sum", "softmin"] = "sum"
    temperature: float = 0.005
    joint_limits: TermConfig = field(default_factory=TermConfig)
    self_collision: TermConfig = field(default_factory=TermConfig)
    obstacles: TermConfig = field(default_factory=TermConfig)
    # another geodesic variant of the config, listed before this one: this variant's solve
    # starts from that variant's geodesics instead of the straight line (a continuation, e.g.
    # a compact-support barrier from the long-range inverse barrier's paths); solver.starts
    # then applies to the source, whose kept geodesics are this variant's one start
    initial_guess: str | None = None

    def validate(self, path: str) -> None:
        self._refuse_what_does_not_apply(path)
        if self.metric != "barrier":
            return
        _require(
            self.barrier is not None,
            f"{path}.barrier",
            "a barrier variant needs barrier: exp | log | inv | inv_pow | compact.",
        )
        for where, holder in self._parameter_holders(path):
            for key in ("sigma", "lam", "d0"):  # as the barrier would refuse them, with the key's path
                value = getattr(holder, key)
                if value is not None:
                    _require(
                        math.isfinite(value) and value > 0,
                        f"{where}.{key}",
                        f"must be a finite number > 0, got {value}.",
                    )
            if holder.n is not None:
                _require(holder.n >= 1, f"{where}.n", f"must be an integer >= 1, got {holder.n}.")
        _require(math.isfinite(self.damping) and self.damping > 0, f"{path}.damping", "must be a finite number > 0.")
        _require(
            math.isfinite(self.temperature) and self.temperature > 0,
            f"{path}.temperature",
            "must be a finite number > 0 (m).",
        )
        _require(
            self.scale == "none" or self.form == "rank_one",
            f"{path}.scale",
            f"scale: kinetic applies to form: rank_one only (here form: {self.form}); remove one of them.",
        )
        _require(
            self.aggregation == "sum" or self.form != "pullback",
            f"{path}.aggregation",
            "aggregation: softmin needs a direction per region; use form: rank_one or isotropic.",
        )
        _require(
            self.temperature == VariantConfig.temperature or self.aggregation == "softmin",
            f"{path}.temperature",
            "the temperature applies to aggregation: softmin only; remove it or set aggregation: softmin.",
        )
        _require(
            any(getattr(self, term).enabled for term in _TERMS),
            path,
            "a barrier variant with every term disabled has no barrier; enable a term or use metric: kinetic.",
        )

        for term in _TERMS:  # as build_metric makes them
            override = getattr(self, term)
            if not override.enabled:
                continue
            params = self.barrier_params(term)
            for key, barrier in (("lam", "exp"), ("d0", "compact")):  # the term's own or the variant's
                _require(
                    self.barrier != barrier or key in params,
                    f"{path}.{key}",
                    f"the {barrier} barrier needs {key} > 0 (here or in {path}.{term}.{key}).",
                )
            try:
                make_barrier(self.barrier, **params)
            except MetricError as error:
                own = any(getattr(override, k) is not None for k in BARRIER_PARAMS[self.barrier])
                where = f"{path}.{term}" if own else path  # the term's override, or the variant's value
                raise ConfigFileError(f"{where}: {error}") from None

    def _refuse_what_does_not_apply(self, path: str) -> None:
        """A parameter set to something other than its default where it has no effect is
        refused (it would be ignored, yet recorded in the run's config.yaml): barrier
        settings on an M or CollisionIK variant, and barrier parameters the chosen barrier
        does not take. Defaults pass, so a run's own config.yaml loads again."""
        defaults = VariantConfig()
        if self.metric != "barrier":
            for key in _BARRIER_SETTINGS:
                _require(
                    getattr(self, key) == getattr(defaults, key),
                    f"{path}.{key}",
                    f"does not apply to metric: {self.metric} (it has no barrier); remove it.",
                )
            return
        if self.barrier is None:
            return  # validate() says what is missing
        takes = BARRIER_PARAMS[self.barrier]
        for where, holder in self._parameter_holders(path):
            for key in ("lam", "n", "d0"):
                _require(
                    key in takes or getattr(holder, key) is None,
                    f"{where}.{key}",
                    f"the {self.barrier} barrier takes {', '.join(takes)} only; remove {key}.",
                )

    def _parameter_holders(self, path: str):
        """(YAML path, holder) of the barrier parameters: the variant, then each term override."""
        return [(path, self), *((f"{path}.{term}", getattr(self, term)) for term in _TERMS)]

    def barrier_params(self, term: str) -> dict:
        override = getattr(self, term)
        params = {}
        for key in BARRIER_PARAMS[self.barrier]:
            value = getattr(override, key) if getattr(override, key) is not None else getattr(self, key)
            if value is not None:
                params[key] = value
        return params


#: every field of a variant that only a barrier variant uses
_BARRIER_SETTINGS = tuple(f.name for f in fields(VariantConfig) if f.name not in ("metric", "initial_guess"))


@dataclass(frozen=True)
class SolverConfig:
    num_control_points: int = 6
    num_samples: int = 32
    max_iterations: int = 150
    refinements: int = 2
    starts: int = 1  # initial guesses per geodesic, solved as one batch; the best is kept

    def validate(self, path: str) -> None:
        for key in ("num_control_points", "num_samples", "max_iterations", "starts"):
            _require(getattr(self, key) >= 1, f"{path}.{key}", "must be >= 1.")
        _require(self.refinements >= 0, f"{path}.refinements", "must be >= 0.")


@dataclass(frozen=True)
class EvaluationConfig:
    mesh_check: bool = True
    mesh_check_stride: int = 5  # check every n-th sample on the meshes (coal is slow)

    def validate(self, path: str) -> None:
        _require(self.mesh_check_stride >= 1, f"{path}.mesh_check_stride", "must be >= 1.")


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
    certify: CertifyConfig | None = None  # continuous certification (None: the sample check only)
    data_dir: str | None = None
    timing: Literal["human", "limits", "both"] = "both"  # which timed trajectories to write (timing/)
    paper: dict[str, dict[str, float | None]] = field(default_factory=dict)  # published numbers

    def validate(self, path: str) -> None:
        _require(bool(self.variants), "variants", "give at least one variant.")
        motion = self.scene.motion
        if motion is not None and self.robot.arm != "arm":
            _require(
                motion.arm == self.robot.arm,
                "robot.arm",
                f"is '{self.robot.arm}' but scene.motion.arm is '{motion.arm}'; give both the same arm "
                "(robot.arm defaults to 'right').",
            )
        for name in self.variants:
            _require(
                name.replace("_", "").isalnum(), f"variants.{name}", "variant names use letters, digits and '_' only."
            )
        names = list(self.variants)
        for i, (name, variant) in enumerate(self.variants.items()):
            source = variant.initial_guess
            if source is None:
                continue
            where = f"variants.{name}.initial_guess"
            _require(variant.metric != "collision_ik", where, "CollisionIK solves no geodesics; remove initial_guess.")
            _require(
                source in names[:i],
                where,
                f"'{source}' is not a variant listed before '{name}' (variants run in the order given: "
                f"{', '.join(names)}); name an earlier one, or move it up.",
            )
            _require(
                self.variants[source].metric != "collision_ik",
                where,
                f"'{source}' is CollisionIK, which solves no geodesics; name a geodesic variant.",
            )

        name = self.robot.name
        _require(
            name in ROBOTS,
            "robot.name",
            f"unknown robot '{name}'; known robots are {', '.join(ROBOTS)} (another URDF arm loads from "
            "Python: load_robot('robot.urdf', base_link=..., end_link=...)).",
        )
        _require(
            self.robot.other_arm is None or name in COLLISION_MODELS,
            "robot.other_arm",
            f"robot '{name}' has no collision model (robots with one: {', '.join(COLLISION_MODELS)}), so "
            "a held other arm would be neither avoided nor scored; remove it.",
        )
        _require(
            not self.scene.obstacles or self.robot.name in COLLISION_MODELS,
            "scene.obstacles",
            f"robot '{self.robot.name}' has no collision model (robots with one: "
            f"{', '.join(COLLISION_MODELS)}), so obstacles would be neither avoided nor scored; "
            "remove them or use such a robot.",
        )

        # (the variant names under a score are not checked: a config trimmed to fewer variants,
        # e.g. by `transfer --variants`, keeps the paper's numbers of the others)
        for key in self.paper:
            _require(key in SCORE_KEYS, f"paper.{key}", f"is not a score; scores are: {', '.join(SCORE_KEYS)}.")

    @property
    def initial_guesses(self) -> dict[str, str]:
        """Variant -> the variant it continues from (``initial_guess``), for those that do."""
        return {v: c.initial_guess for v, c in self.variants.items() if c.initial_guess is not None}

    def with_data_dir(self, data_dir: str | Path | None = None) -> ExperimentConfig:
        """This config with the data directory its motion resolves against made absolute:
        ``data_dir`` (``--data-dir``), else the config's own ``data_dir``, else
        :func:`default_data_dir` (``$GEODESIC_TRANSFER_DATA``); with none of them, the folder of
        an absolute motion file, and a relative one is refused, naming the three ways. The one
        place a motion path is resolved (:func:`load_experiment` calls it); the config records
        the directory, so a run's config.yaml reproduces it. A scene without a motion is
        returned as it is."""
        if self.scene.motion is None:
            return self
        given = data_dir or self.data_dir or default_data_dir()
        if given:
            return replace(self, data_dir=str(Path(given).expanduser().resolve()))
        file = Path(self.scene.motion.file)
        if file.is_absolute():
            return replace(self, data_dir=str(file.parent))
        raise ConfigFileError(no_data_dir_message(f"scene.motion.file: '{file}'"))

    @property
    def motion_path(self) -> Path | None:
        """The motion file (None without a motion): ``scene.motion.file`` if absolute, else
        relative to ``data_dir`` (resolved by :meth:`with_data_dir` when the config loads)."""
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
        path = self.motion_path
        assert path is not None, "a scene without a motion has no motion file"
        if not path.is_file():
            raise ConfigFileError(
                f"scene.motion.file: '{self.scene.motion.file}' not found (searched {path}; data "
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


def load_experiment(source: str | Path | dict, *, data_dir: str | Path | None = None) -> ExperimentConfig:
    """Load and validate an experiment from a YAML file or a mapping. Barrier parameters left
    out take the barrier's default (the compact barrier's n), written into the config, so a
    run's config.yaml keeps reproducing it if a default changes. A motion's data directory is
    resolved here (:meth:`ExperimentConfig.with_data_dir`; ``data_dir``, e.g. ``--data-dir``,
    wins over the config's)."""
    data = load_yaml(source) if not isinstance(source, dict) else source
    config = parse_dataclass(ExperimentConfig, data)
    config = replace(config, variants={name: _with_barrier_defaults(v) for name, v in config.variants.items()})
    return config.with_data_dir(data_dir)


def _with_barrier_defaults(variant: VariantConfig) -> VariantConfig:

    if variant.metric != "barrier":
        return variant
    defaults = {
        f.name: f.default
        for f in fields(BARRIER_KINDS[variant.barrier])
        if f.name in BARRIER_PARAMS[variant.barrier] and f.default is not MISSING and getattr(variant, f.name) is None
    }
    return replace(variant, **defaults) if defaults else variant


def load_shipped_experiment(name: str, *, mesh_check: bool | None = None, data_dir=None) -> ExperimentConfig:
    """The shipped config ``name``, with ``evaluation.mesh_check`` set when given (benchmarks
    leave the slow mesh check out), its motion resolved against ``data_dir`` when given."""
    data = load_yaml(shipped_config(name))
    if mesh_check is not None:
        data.setdefault("evaluation", {})["mesh_check"] = mesh_check
    return load_experiment(data, data_dir=data_dir)


def load_experiment_file(
    given: str | Path, overrides: list[str] | tuple[str, ...] | None = None, *, data_dir=None
) -> ExperimentConfig:
    """The experiment of a config file (``given``: a path, or a shipped config's name) with
    the ``--set KEY=VALUE`` ``overrides`` applied and its motion resolved against ``data_dir``
    (``--data-dir``) when given; a transfer config (its motion file left
    for ``transfer`` to set) is refused with a pointer to that command."""

    path = config_file(given)
    data = load_yaml(path)
    scene = data.get("scene") if isinstance(data, dict) else None
    motion = scene.get("motion") if isinstance(scene, dict) else None
    if isinstance(motion, dict) and not motion.get("file"):
        raise ConfigFileError(
            f"{given}: this is a transfer config (its scene.motion.file is empty: `transfer` sets it from "
            f"its MOTION argument), not an experiment config; use `geodesic-transfer transfer MOTION.xml "
            f"--config {given}`."
        )
    return load_experiment(apply_overrides(data, overrides), data_dir=data_dir)
