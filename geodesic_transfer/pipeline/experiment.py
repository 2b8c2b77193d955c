"""Run one experiment: its scene (:func:`prepare_scene`: the arm, the regions and the key
configurations, ``pipeline/keys.py``) -> one batched geodesic solve per variant
(:func:`run_variant`) -> executed trajectory at the motion's rate -> scores.

Independent geodesics (all segments of a motion) are solved in ONE batched call per
variant. The trajectory of a segment g is its geodesic traversed over the human segment's
duration, sampled at the motion's rate; segments are concatenated without repeating the
shared boundary samples.

One concept, the run of one experiment: the scene, the variant runs (geodesic or CollisionIK),
their concatenated trajectories and the comparison with M; the stages it composes live in
their own modules.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import torch

from geodesic_transfer.baselines.collision_ik import CollisionIKWeights, orientations_between, plan_collision_ik
from geodesic_transfer.certification.solver import SplineCertifier
from geodesic_transfer.collision.mesh_check import MeshCollisionChecker
from geodesic_transfer.collision.obstacles import base_from_world
from geodesic_transfer.collision.other_arm import first_beyond_limits, other_arm
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider, share_evaluation
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.config.experiment import ExperimentConfig
from geodesic_transfer.errors import (
    EXIT_OK,
    EXIT_SOLVER_FAILURE,
    CollisionModelError,
    ConfigFileError,
    ConfigurationError,
    RobotModelError,
    SolverError,
)
from geodesic_transfer.evaluation.scores import (
    SegmentStarts,
    SolveInfo,
    Trajectory,
    compare_to_kinetic,
    hand_reference_on,
    kinetic_free_samples,
    points_at,
    score_trajectory,
)
from geodesic_transfer.geodesics.bvp import SolverSettings, solve_geodesic
from geodesic_transfer.geodesics.constraints import constraints_from_metric
from geodesic_transfer.geodesics.timing import time_parameterize
from geodesic_transfer.metrics import JointLimitMetric, SumMetric
from geodesic_transfer.metrics.barriers import BARRIER_KINDS
from geodesic_transfer.metrics.regions import RegionAvoidingMetric
from geodesic_transfer.pipeline.executable import Timings, not_executable_message, time_variant
from geodesic_transfer.pipeline.keys import check_end_points, motion_keys, single_scene_keys
from geodesic_transfer.pipeline.variants import build_metric
from geodesic_transfer.progress import GeodesicProgress
from geodesic_transfer.robot import load_robot
from geodesic_transfer.robot.frames import transform_points
from geodesic_transfer.robot.registry import has_collision_model
from geodesic_transfer.scene import KeyConfigurations, Scene


@dataclass(frozen=True)
class VariantResult:
    name: str
    times: torch.Tensor  # (T,)
    q: torch.Tensor  # (T, d)
    qd: torch.Tensor  # (T, d)
    scores: dict
    series: dict
    energy_history: torch.Tensor | None  # (I, G) solver energy per iteration
    reasons: tuple[str, ...]
    control_points: torch.Tensor | None = None  # (G, K, d) of the solved splines (None: CollisionIK)
    segment_starts: SegmentStarts | None = None  # the velocity jumps between geodesics (None: CollisionIK)
    timings: Timings | None = None  # the human and the executable timing (pipeline/executable.py)


@dataclass(frozen=True)
class ExperimentResult:
    config: ExperimentConfig
    scene: Scene
    variants: dict[str, VariantResult]
    T_world_base: torch.Tensor
    seconds: float

    @property
    def arm(self):
        return self.scene.arm

    @property
    def keys(self) -> KeyConfigurations:
        return self.scene.key_configurations

    @property
    def obstacles(self) -> list[dict]:
        return self.scene.obstacles

    @property
    def collision_model(self):
        """The model the providers used (None for robots without one)."""
        return self.scene.self_provider.model if self.scene.self_provider is not None else None

    def in_world(self, points: torch.Tensor) -> np.ndarray:
        """Base-frame points (..., 3) in the world frame, as numpy."""
        return transform_points(self.T_world_base, points).numpy()

    def uncertified(self) -> dict[str, str]:
        """The variants that promise avoidance (a strict barrier) but are not certified, each
        with the solver's reasons: a solver failure (exit code 3)."""
        out = {}
        for name, result in self.variants.items():
            if has_strict_barrier(self.config.variants[name]) and not result.scores["certified"]:
                out[name] = "; ".join(dict.fromkeys(result.reasons)) or "not certified"
        return out


def has_strict_barrier(variant) -> bool:
    """Whether a variant promises avoidance (a strict barrier: log, inv, inv_pow, compact) and so
    can be certified; M, the exponential barrier and CollisionIK cannot."""

    return variant.metric == "barrier" and BARRIER_KINDS[variant.barrier].is_strict


def uncertified_messages(failed: dict[str, dict[str, str]]) -> list[str]:
    """One 'solver failure' line per uncertified variant of experiments
    ``{name: ExperimentResult.uncertified()}``."""
    return [
        f"solver failure: {experiment}: variant '{name}' is not certified: {why}"
        for experiment, variants in failed.items()
        for name, why in variants.items()
    ]


def report_uncertified(failed: dict[str, dict[str, str]]) -> int:
    """Print :func:`uncertified_messages` to stderr (a solver failure: also under --quiet);
    returns the exit code they mean (EXIT_SOLVER_FAILURE if any, else EXIT_OK)."""
    for line in uncertified_messages(failed):
        print(line, file=sys.stderr, flush=True)
    return EXIT_SOLVER_FAILURE if any(failed.values()) else EXIT_OK


def _percent(value) -> str:
    return "n/a" if value is None else f"{value}%"


def _arm_side(config: ExperimentConfig) -> str:
    return config.scene.motion.arm if config.scene.motion is not None else config.robot.arm


def build_arm(config: ExperimentConfig):
    """The arm of ``config.robot``; a robot name, limit or torso height the robot refuses is
    bad input of the ``robot`` section."""
    limits = {k: (v[0], v[1]) for k, v in config.robot.limits.items()}
    try:
        return load_robot(config.robot.name, _arm_side(config), limits=limits, torso_height=config.robot.torso_height)
    except (RobotModelError, ConfigurationError) as error:
        # (robot.name is checked when the config loads: only the registry's robots get here;
        # load_robot's arguments are the robot section's fields of the same names, except the
        # arm, which a motion scene takes from scene.motion.arm)
        field = getattr(error, "argument", None)
        if field == "arm" and config.scene.motion is not None:
            raise ConfigFileError(f"scene.motion.arm: {error}") from None
        raise ConfigFileError(f"robot{'.' + field if field else ''}: {error}") from None


def build_providers(arm, config: ExperimentConfig, obstacles: list[dict]):
    """The self-collision and obstacle providers (sharing one evaluation) and the mesh check
    of ``arm`` in ``config`` (None each for a robot without a collision model)."""
    if not has_collision_model(arm.robot):  # the config refuses obstacles for such robots
        return None, None, None

    model = load_collision_model(robot=arm.robot)
    other = config.robot.other_arm
    if other is not None:
        _check_other_arm(arm, other)
    try:
        self_provider = SelfCollisionProvider(arm, model, other_arm_q=other)
    except (CollisionModelError, ConfigurationError) as error:
        raise ConfigFileError(f"robot.other_arm: {error}") from None
    obstacle_provider = ObstacleProvider(arm, model, obstacles=obstacles) if obstacles else None
    share_evaluation(self_provider, obstacle_provider)  # one kernel pass per energy evaluation
    mesh = None
    if config.evaluation.mesh_check:
        mesh = MeshCollisionChecker(arm, model, obstacles=obstacles, other_arm_q=other)
    return self_provider, obstacle_provider, mesh


def _check_other_arm(arm, values: list[float]) -> None:
    """``robot.other_arm``: one value per joint of the other arm, within its limits."""

    try:
        other = other_arm(arm)
    except CollisionModelError as error:
        raise ConfigFileError(f"robot.other_arm: {error}") from None
    if len(values) != other.dof:
        raise ConfigFileError(
            f"robot.other_arm: {len(values)} values given; the {other.arm} arm has {other.dof} joints "
            f"({', '.join(other.joint_names)})."
        )
    i = first_beyond_limits(other, values)
    if i is not None:
        lo, hi = float(other.lower[i]), float(other.upper[i])
        raise ConfigFileError(
            f"robot.other_arm[{i}]: {values[i]} is outside the limits [{lo!r}, {hi!r}] of "
            f"{other.joint_names[i]}; give a value within them."
        )


def _concatenate(timed_segments, offsets):
    """The executed trajectory (times, q, qd) of timed segments, and its segment starts:
    the sample index of each boundary (G - 1,) and the velocity (G - 1, d) the next segment
    starts with there. At a boundary the velocity jumps (each geodesic is timed on its own):
    the boundary sample, the previous segment's last, keeps that segment's end velocity."""
    times, q, qd, index, start_qd = [], [], [], [], []
    length = 0
    for g, timed in enumerate(timed_segments):
        start = 0 if g == 0 else 1  # the boundary sample is the previous segment's last
        if g:
            index.append(length - 1)
            start_qd.append(timed.velocities[0, 0])
        times.append(timed.times[start:] + offsets[g])
        q.append(timed.positions[0, start:])
        qd.append(timed.velocities[0, start:])
        length += len(times[-1])
    d = q[0].shape[-1]
    starts = SegmentStarts(
        torch.tensor(index, dtype=torch.long),
        torch.stack(start_qd) if start_qd else torch.zeros(0, d, dtype=qd[0].dtype),
    )
    return torch.cat(times), torch.cat(q), torch.cat(qd), starts


@dataclass(frozen=True)
class RunSettings:
    """How the variants of a run are solved: the geodesic solver's settings, the continuous
    certifier (config ``certify``; None: the sample check only) and the run's progress
    display (None: none)."""

    solver: SolverSettings
    certifier: SplineCertifier | None = None
    progress: GeodesicProgress | None = None


def run_variant(
    name: str,
    variant,
    scene: Scene,
    settings: RunSettings,
    *,
    initial_control_points: torch.Tensor | None = None,
) -> VariantResult:
    """Solve (or, for CollisionIK, track) one variant in ``scene`` and score its executed
    trajectory; ``initial_control_points`` (G, K, d) start the geodesic solve instead of the
    straight line (as its one start: ``settings.solver.starts`` bends straight lines)."""
    started = time.perf_counter()
    arm, keys, solver, certifier = scene.arm, scene.key_configurations, settings.solver, settings.certifier
    G = scene.num_geodesics
    energy_history = None
    control_points = None
    reasons: tuple[str, ...] = ()
    continuous = None  # the continuous certificate (config `certify`)
    if variant.metric == "collision_ik":
        times = torch.arange(0.0, float(keys.times[-1]) + 0.5 / keys.rate, 1.0 / keys.rate, dtype=torch.float64)
        targets = _interpolate_hand(keys, times, arm)
        human = hand_reference_on(times, keys) is not None
        # between a start and a goal, their hand orientations (slerped) are the orientation goal;
        # a human hand path gives positions only (key orientations of position-only IK are no
        # goal of the human's, and tracking them pulls the hand off the path)
        orientations = None if human else orientations_between(arm.link_pose(keys.q)[:, :3, :3], keys.times, times)
        q = plan_collision_ik(
            arm,
            keys.q[0],
            targets,
            providers=scene.providers,
            weights=variant.weights or CollisionIKWeights(),
            orientation_targets=orientations,
            dt=1.0 / keys.rate,
            detours=not human,  # a human hand path is followed as it is
        ).q
        qd = torch.gradient(q, spacing=(times,), dim=0)[0]
        certified, geodesics, segment_starts = False, 0, None
    else:
        metric = build_metric(arm, variant, scene.self_provider, scene.obstacle_provider)
        strict = constraints_from_metric(metric, strict_only=True)
        # solve_geodesic refuses end points inside a region (naming the problems); the variant
        # name is added here, where it is known
        with (settings.progress or GeodesicProgress(name, 0, enabled=False)).stage(name, G) as update:
            try:
                solution = solve_geodesic(
                    metric,
                    keys.q[:-1],
                    keys.q[1:],
                    solver if initial_control_points is None else replace(solver, starts=1),
                    initial_control_points=initial_control_points,
                    callback=lambda it, energy: update(it + 1, f"energy {float(energy.nansum()):.4g}"),
                )
            except SolverError as error:
                raise SolverError(f"variant '{name}': {error}") from None
        durations = torch.diff(keys.times)
        timed = [time_parameterize(solution.spline.problem(g), float(durations[g]), keys.rate) for g in range(G)]
        times, q, qd, segment_starts = _concatenate(timed, keys.times[:-1])
        certified = bool(solution.certified.all()) and bool(solution.converged.all()) and bool(len(strict.checks))
        geodesics = G
        energy_history = solution.energy_history
        reasons = solution.reasons
        control_points = solution.spline.control_points.detach()
    seconds = time.perf_counter() - started  # the trajectory is ready: solve + timing
    if certifier is not None and variant.metric != "collision_ik" and len(strict.checks):
        continuous = {**certifier(solution.spline), "sample_certified": certified}  # config `certify`
        certified = certified and continuous["proven"]
    scores, series = score_trajectory(
        Trajectory(times, q, qd, segment_starts), scene, SolveInfo(geodesics, certified, seconds)
    )
    if continuous is not None:
        scores.update(SplineCertifier.scores(continuous))
        reasons = reasons + tuple(continuous["findings"][:3])
    if variant.metric != "collision_ik":
        barriers = _barrier_series(metric, q)
        if barriers:
            series["barrier"] = barriers
    return VariantResult(name, times, q, qd, scores, series, energy_history, reasons, control_points, segment_starts)


def _barrier_series(metric, q: torch.Tensor) -> dict[str, torch.Tensor]:
    """Per time step, the largest barrier value of each barrier term (for logging). Computed
    from all regions: b(min d) would not do, the exponential barrier is not monotone inside
    a region."""

    out = {}
    with torch.no_grad():
        for term in metric.terms if isinstance(metric, SumMetric) else (metric,):
            if isinstance(term, JointLimitMetric):
                out["joint_limits"] = (
                    term.barrier.evaluate_clamped(term.margins(q), term.floor).flatten(1).max(-1).values
                )
            elif isinstance(term, RegionAvoidingMetric):
                values = term.barrier_values(q)
                if values.shape[-1]:
                    out[term.kind] = values.max(-1).values
    return out


def _interpolate_hand(keys: KeyConfigurations, times: torch.Tensor, arm) -> torch.Tensor:
    """Hand targets for CollisionIK: the scaled human hand path, else the key poses."""
    reference = hand_reference_on(times, keys)
    if reference is not None:
        return reference
    targets = keys.hand_targets if keys.hand_targets is not None else arm.link_pose(keys.q)[:, :3, 3]
    return points_at(times, keys.times, targets)


def solver_settings(config: ExperimentConfig) -> SolverSettings:
    """The geodesic solver settings of a config's ``solver`` section."""
    s = config.solver
    return SolverSettings(
        num_control_points=s.num_control_points,
        num_samples=s.num_samples,
        max_iterations=s.max_iterations,
        refinements=s.refinements,
        starts=s.starts,
    )


def prepare_scene(config: ExperimentConfig, *, log: Callable[[str], None] = print, segmentation=None) -> Scene:
    """The :class:`~geodesic_transfer.scene.Scene` of ``config``: a motion is retargeted (its
    path resolved when the config loaded; ``segmentation``: its segmentation when already
    made, :func:`~geodesic_transfer.pipeline.keys.motion_segmentation`), a start and goal are
    checked against the joint limits and the collision model (bad input, before any solve)."""
    motion = config.scene.motion
    motion_path = config.existing_motion_path() if motion is not None else None  # before any work
    arm = build_arm(config)
    obstacles = [o.to_mapping() for o in config.scene.obstacles]
    self_provider, obstacle_provider, mesh_checker = build_providers(arm, config, obstacles)
    if motion is not None and motion_path is not None:
        log(f"[{config.name}] retargeting {motion.file} ({motion.arm} arm)")
        keys = motion_keys(arm, config, motion_path, (self_provider, obstacle_provider), segmentation=segmentation)
    else:
        keys = single_scene_keys(arm, config)
        check_end_points(arm, keys, self_provider, obstacle_provider)
    return Scene(
        arm=arm,
        keys=keys,
        obstacles=obstacles,
        self_provider=self_provider,
        obstacle_provider=obstacle_provider,
        mesh_checker=mesh_checker,
        mesh_stride=config.evaluation.mesh_check_stride,
        motion_path=motion_path,
    )


def _with_kinetic_comparison(results: dict[str, VariantResult]) -> dict[str, VariantResult]:
    """Every variant's scores with :data:`COMPARISON_KEYS` against the M variant's geodesics."""
    kinetic = results["kinetic"]
    free = kinetic_free_samples(kinetic.series)
    return {
        name: replace(
            result,
            scores={
                **result.scores,
                **compare_to_kinetic(result.scores, result.q, kinetic.scores, kinetic.q, free),
            },
        )
        for name, result in results.items()
    }


def run_experiment(
    config: ExperimentConfig, *, log: Callable[[str], None] = print, progress: bool = False, segmentation=None
) -> ExperimentResult:
    """Run every variant of ``config`` (loaded by ``load_experiment``, which resolved its
    motion's data directory and records it, so the result's ``config.yaml`` reproduces the
    run); returns trajectories and scores (writes nothing). ``segmentation``: the motion's,
    when already made (:func:`prepare_scene`)."""
    if config.robot.arm == "both":
        raise ConfigFileError(
            "robot.arm: 'both' is solved by geodesic_transfer.pipeline.joint_arms.run_two_arms "
            "(the `experiment` command does this); run_experiment solves one arm."
        )
    started = time.perf_counter()
    scene = prepare_scene(config, log=log, segmentation=segmentation)
    arm, keys = scene.arm, scene.key_configurations
    log(f"[{config.name}] {scene.num_geodesics} geodesic(s), {len(config.variants)} variant(s)")
    solver = solver_settings(config)
    certifier = None
    if config.certify is not None and scene.self_provider is not None:
        certifier = SplineCertifier.build(
            arm,
            scene.self_provider.model,
            scene.obstacles,
            config.robot.other_arm,
            config.certify.geometry,
            solver.dense_factor * solver.num_samples + 1,
        )
    solved = sum(v.metric != "collision_ik" for v in config.variants.values())  # variants of geodesics
    tracker = GeodesicProgress(config.name, (len(keys.q) - 1) * solved, enabled=progress)
    log = tracker.logging(log)
    settings = RunSettings(solver, certifier, tracker)
    results: dict[str, VariantResult] = {}
    for name, variant in config.variants.items():
        result = run_variant(
            name,
            variant,
            scene,
            settings,
            # a continuation: the geodesics of an earlier variant (the config checks the order)
            initial_control_points=None
            if variant.initial_guess is None
            else results[variant.initial_guess].control_points,
        )
        sc = result.scores
        log(
            f"[{config.name}] {name}: joint limits {sc['joint_limit_violation_pct']}%, self "
            f"{_percent(sc['self_collision_pct'])}, obstacle {sc['obstacle_collision_pct']}%, l_M "
            f"{sc['length_kinetic']}, "
            + (
                f"certified {'yes' if sc['certified'] else 'NO'}"
                if has_strict_barrier(variant)
                else "no strict barrier"
            )
            + f" ({sc['solve_seconds']} s"
            + (f", from {variant.initial_guess}'s geodesics)" if variant.initial_guess else ")")
        )
        timings = time_variant(arm, config, keys, result)
        result = replace(result, scores={**result.scores, **timings.scores}, timings=timings)
        warning = not_executable_message(config.name, name, arm.name, result.scores)
        if warning:
            log(warning)
        results[name] = result
    tracker.close()
    if "kinetic" in results and config.variants["kinetic"].metric == "kinetic":
        results = _with_kinetic_comparison(results)

    T_world_base = torch.linalg.inv(base_from_world(arm))
    return ExperimentResult(config, scene, results, T_world_base, time.perf_counter() - started)
