"""Run one experiment: key configurations -> one batched geodesic solve per variant ->
executed trajectory at the motion's rate -> scores.

Independent geodesics (all segments of a motion) are solved in ONE batched call per
variant. The trajectory of a segment g is its geodesic traversed over the human segment's
duration, sampled at the motion's rate; segments are concatenated without repeating the
shared boundary samples.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from geodesic_transfer.config.experiment import COLLISION_MODELS, ExperimentConfig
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
    compare_to_kinetic,
    kinetic_free_samples,
    score_trajectory,
)
from geodesic_transfer.geodesics.bvp import SolverSettings, solve_geodesic
from geodesic_transfer.geodesics.constraints import constraints_from_metric
from geodesic_transfer.geodesics.timing import time_parameterize
from geodesic_transfer.pipeline.executable import Timings, not_executable_message, time_variant
from geodesic_transfer.pipeline.variants import build_metric
from geodesic_transfer.progress import GeodesicProgress
from geodesic_transfer.robot import load_robot
from geodesic_transfer.robot.chain import transform_points

RATE_SINGLE = 100.0  # Hz, sampling of single-geodesic scenes


@dataclass(frozen=True)
class KeyConfigurations:
    """Robot configurations at the key poses (G+1, d), their times (G+1,) s, the hand targets
    (G+1, 3) in the base frame (None for joint-space targets), and the sampling rate."""

    q: torch.Tensor
    times: torch.Tensor
    hand_targets: torch.Tensor | None
    rate: float
    hand_reference: torch.Tensor | None = None  # (T, 3) scaled human hand path, base frame
    reference_times: torch.Tensor | None = None
    info: dict = field(default_factory=dict)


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
    arm: object
    keys: KeyConfigurations
    variants: dict[str, VariantResult]
    obstacles: list[dict]
    T_world_base: torch.Tensor
    seconds: float
    collision_model: object | None = None  # the model the providers used (None for other robots)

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
    from geodesic_transfer.metrics.barriers import BARRIER_KINDS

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


def _providers(arm, config: ExperimentConfig, obstacles: list[dict]):
    if arm.robot not in COLLISION_MODELS:  # the config refuses obstacles for such robots
        return None, None, None
    from geodesic_transfer.collision.mesh_check import MeshCollisionChecker
    from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider, share_evaluation
    from geodesic_transfer.collision.robot_geometry import load_collision_model

    model = load_collision_model()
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
    from geodesic_transfer.collision.providers import first_beyond_limits, other_arm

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


def single_scene_keys(arm, config: ExperimentConfig) -> KeyConfigurations:
    from geodesic_transfer.collision.obstacles import base_from_world
    from geodesic_transfer.retarget.ik import neutral_configuration, solve_ik

    T_base_world = base_from_world(arm)
    qs, hands = [], []
    q_prev = neutral_configuration(arm)  # the first hand target is solved from the neutral pose
    for name in ("start", "goal"):
        end = getattr(config.scene, name)
        if end.joints is not None:
            if len(end.joints) != arm.dof:
                raise ConfigFileError(
                    f"scene.{name}.joints: {len(end.joints)} values given; {arm.name} has "
                    f"{arm.dof} joints ({', '.join(arm.joint_names)})."
                )
            q = torch.tensor(end.joints, dtype=torch.float64)
            hands.append(arm.link_pose(q)[:3, 3])
        else:
            target = transform_points(T_base_world, torch.tensor(end.hand, dtype=torch.float64))
            solution = solve_ik(arm, target, q_prev)
            if not solution.reachable:
                raise ConfigFileError(
                    f"scene.{name}.hand: {end.hand} is out of reach of {arm.name}: the nearest "
                    f"reachable hand position is {1e3 * solution.residual_m:.0f} mm away; move the "
                    "target or give joints instead."
                )
            q = solution.q
            hands.append(target)
        qs.append(q)
        q_prev = q
    times = torch.tensor([0.0, config.scene.duration], dtype=torch.float64)
    return KeyConfigurations(torch.stack(qs), times, torch.stack(hands), RATE_SINGLE)


def motion_keys(arm, config: ExperimentConfig, data_dir=None, providers=()) -> KeyConfigurations:
    from geodesic_transfer.motion import load_motion
    from geodesic_transfer.retarget import retarget_motion
    from geodesic_transfer.retarget.clearance import clear_key_configurations
    from geodesic_transfer.retarget.keyposes import map_key_poses

    mc = config.scene.motion
    motion = load_motion(config.motion_path(data_dir), repair_nan=mc.repair_nan)
    end = mc.end_frame if mc.end_frame is not None else motion.num_frames
    if mc.start_frame >= motion.num_frames:
        raise ConfigFileError(
            f"scene.motion.start_frame: {mc.start_frame} is beyond the motion's {motion.num_frames} "
            f"frames; choose 0 <= start_frame < {motion.num_frames}."
        )
    if end > motion.num_frames:
        raise ConfigFileError(
            f"scene.motion.end_frame: {end} is beyond the motion's {motion.num_frames} frames; "
            f"choose end_frame <= {motion.num_frames} or leave it out (the motion's end)."
        )
    motion = motion.slice_frames(mc.start_frame, end)
    result = retarget_motion(motion, mc.arm, arm, tolerance=mc.tolerance, distance=mc.distance, method=mc.method)
    segmentation, keyposes, robot_keys = result[:3]
    # the scaled human hand path at every frame: the reference of hand_path_deviation_m
    every_frame = map_key_poses(motion, mc.arm, arm, list(range(motion.num_frames)))
    reference = torch.as_tensor(every_frame.positions_robot, dtype=torch.float64).clone()
    reference_times = every_frame.times - every_frame.times[0]
    times = torch.as_tensor(robot_keys.times, dtype=torch.float64)
    times = times - times[0]
    targets = torch.as_tensor(keyposes.positions_robot, dtype=torch.float64)
    q_keys, _ = clear_key_configurations(arm, torch.as_tensor(robot_keys.q, dtype=torch.float64), targets, providers)
    return KeyConfigurations(
        q_keys,
        times,
        targets,
        float(motion.frame_rate),
        hand_reference=reference,
        reference_times=reference_times,
        info={"motion": motion, "segmentation": segmentation, "keyposes": keyposes, "robot_keys": robot_keys},
    )


def _check_end_points(arm, keys: KeyConfigurations, self_provider, obstacle_provider) -> None:
    """Refuse a start or goal beyond a joint limit, in self-collision or inside an obstacle."""
    with torch.no_grad():
        for i, field_name in enumerate(("scene.start", "scene.goal")):
            q = keys.q[i : i + 1]
            margin = torch.minimum(q - arm.lower, arm.upper - q)[0]
            if bool((margin < 0).any()):  # a limit itself is within (inclusive bounds)
                j = int(torch.argmin(margin))
                raise ConfigFileError(
                    f"{field_name}: joint '{arm.joint_names[j]}' = {float(q[0, j]):.4g} is outside "
                    f"its limits [{float(arm.lower[j]):.4g}, {float(arm.upper[j]):.4g}]."
                )
            for kind, provider in (("self-collision", self_provider), ("an obstacle", obstacle_provider)):
                if provider is None or not provider.num_regions:
                    continue
                d = provider.distances(q).distance[0]
                if bool((d <= 0).any()):
                    r = int(torch.argmin(d))
                    names = getattr(provider, "region_names", None)
                    what = f" ({names[r]})" if names else ""
                    raise ConfigFileError(
                        f"{field_name}: the configuration is in {kind}{what}, distance "
                        f"{float(d[r]):.4g} m; move it or the obstacle (scene.obstacles)."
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


def run_variant(
    name,
    variant,
    arm,
    keys: KeyConfigurations,
    settings: SolverSettings,
    self_provider,
    obstacle_provider,
    mesh_checker,
    mesh_stride: int,
    progress: GeodesicProgress | None = None,
    initial_control_points: torch.Tensor | None = None,
    certifier=None,
) -> VariantResult:
    """Solve (or, for CollisionIK, track) one variant and score its executed trajectory;
    ``initial_control_points`` (G, K, d) start the geodesic solve instead of the straight line
    (as its one start: ``settings.starts`` bends straight lines)."""
    started = time.perf_counter()
    G = len(keys.q) - 1
    energy_history = None
    control_points = None
    reasons: tuple[str, ...] = ()
    continuous = None  # the continuous certificate (config `certify`)
    if variant.metric == "collision_ik":
        from geodesic_transfer.baselines.collision_ik import solve_collision_ik

        times = torch.arange(0.0, float(keys.times[-1]) + 0.5 / keys.rate, 1.0 / keys.rate, dtype=torch.float64)
        targets = _interpolate_hand(keys, times, arm)
        q = solve_collision_ik(arm, keys.q[0], targets, providers=(self_provider, obstacle_provider))
        qd = torch.gradient(q, spacing=(times,), dim=0)[0]
        certified, geodesics, segment_starts = False, 0, None
    else:
        metric = build_metric(arm, variant, self_provider, obstacle_provider)
        strict = constraints_from_metric(metric, strict_only=True)
        # solve_geodesic refuses end points inside a region (naming the problems); the variant
        # name is added here, where it is known
        with (progress or GeodesicProgress(name, 0, enabled=False)).stage(name, G) as update:
            try:
                solution = solve_geodesic(
                    metric,
                    keys.q[:-1],
                    keys.q[1:],
                    settings if initial_control_points is None else replace(settings, starts=1),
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
    key_idx = [int(torch.argmin((times - t).abs())) for t in keys.times]
    reference = _reference_on(times, keys)
    scores, series = score_trajectory(
        arm,
        times,
        q,
        qd,
        self_provider=self_provider,
        obstacle_provider=obstacle_provider,
        mesh_checker=mesh_checker,
        mesh_stride=mesh_stride,
        keypose_indices=key_idx,
        keypose_targets=keys.hand_targets,
        hand_reference=reference,
        segment_starts=segment_starts,
        geodesics=geodesics,
        certified=certified,
        solve_seconds=seconds,
    )
    if continuous is not None:
        scores.update(certifier.scores(continuous))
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
    from geodesic_transfer.metrics import JointLimitMetric, SumMetric
    from geodesic_transfer.metrics.regions import RegionAvoidingMetric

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


def _points_at(times: torch.Tensor, xp: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Piecewise-linear interpolation of points (N, 3) given at times xp (N,) -> (T, 3)."""
    from geodesic_transfer.geodesics.timing import interpolate

    return torch.stack([interpolate(times, xp, points[:, i]) for i in range(points.shape[1])], -1)


def _interpolate_hand(keys: KeyConfigurations, times: torch.Tensor, arm) -> torch.Tensor:
    """Hand targets for CollisionIK: the scaled human hand path, else the key poses."""
    reference = _reference_on(times, keys)
    if reference is not None:
        return reference
    targets = keys.hand_targets if keys.hand_targets is not None else arm.link_pose(keys.q)[:, :3, 3]
    return _points_at(times, keys.times, targets)


def _reference_on(times: torch.Tensor, keys: KeyConfigurations):
    if keys.hand_reference is None or keys.reference_times is None:
        return None
    return _points_at(times, keys.reference_times, keys.hand_reference)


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


@dataclass(frozen=True)
class Scene:
    """What every variant of an experiment shares: the arm, the obstacles (world-frame
    mappings), the distance providers (None for arms without a collision model), the mesh
    checker (None without ``evaluation.mesh_check``) and the key configurations."""

    arm: object
    obstacles: list
    self_provider: object
    obstacle_provider: object
    mesh_checker: object
    keys: KeyConfigurations


def prepare_scene(config: ExperimentConfig, *, data_dir=None, log: Callable[[str], None] = print) -> Scene:
    """The :class:`Scene` of ``config``: a motion is retargeted, a start and goal are checked
    against the joint limits and the collision model (bad input, before any solve)."""
    if config.scene.motion is not None:
        config.motion_path(data_dir)  # a missing motion file is bad input, before any work
    arm = build_arm(config)
    obstacles = [o.to_mapping() for o in config.scene.obstacles]
    self_provider, obstacle_provider, mesh_checker = _providers(arm, config, obstacles)
    if config.scene.motion is not None:
        log(f"[{config.name}] retargeting {config.scene.motion.file} ({config.scene.motion.arm} arm)")
        keys = motion_keys(arm, config, data_dir, (self_provider, obstacle_provider))
    else:
        keys = single_scene_keys(arm, config)
        _check_end_points(arm, keys, self_provider, obstacle_provider)
    return Scene(arm, obstacles, self_provider, obstacle_provider, mesh_checker, keys)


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
    config: ExperimentConfig, *, data_dir=None, log: Callable[[str], None] = print, progress: bool = False
) -> ExperimentResult:
    """Run every variant of ``config``; returns trajectories and scores (writes nothing).
    The result's config records the data directory a motion was read from (``--data-dir``
    included), so its ``config.yaml`` reproduces the run."""
    started = time.perf_counter()
    if config.scene.motion is not None:
        config = replace(config, data_dir=str(config.resolve_data_dir(data_dir)))
    scene = prepare_scene(config, data_dir=data_dir, log=log)
    arm, keys, obstacles = scene.arm, scene.keys, scene.obstacles
    self_provider, obstacle_provider = scene.self_provider, scene.obstacle_provider
    log(f"[{config.name}] {len(keys.q) - 1} geodesic(s), {len(config.variants)} variant(s)")
    settings = solver_settings(config)
    certifier = None
    if config.certify is not None and scene.self_provider is not None:
        from geodesic_transfer.certification.solver import SplineCertifier

        certifier = SplineCertifier.build(
            arm,
            scene.self_provider.model,
            obstacles,
            config.robot.other_arm,
            config.certify.geometry,
            settings.dense_factor * settings.num_samples + 1,
        )
    results = {}
    solved = sum(v.metric != "collision_ik" for v in config.variants.values())  # variants of geodesics
    tracker = GeodesicProgress(config.name, (len(keys.q) - 1) * solved, enabled=progress)
    log = tracker.logging(log)
    for name, variant in config.variants.items():
        result = run_variant(
            name,
            variant,
            arm,
            keys,
            settings,
            self_provider,
            obstacle_provider,
            scene.mesh_checker,
            config.evaluation.mesh_check_stride,
            progress=tracker,
            # a continuation: the geodesics of an earlier variant (the config checks the order)
            initial_control_points=None
            if variant.initial_guess is None
            else results[variant.initial_guess].control_points,
            certifier=certifier,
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
    from geodesic_transfer.collision.obstacles import base_from_world

    T_world_base = torch.linalg.inv(base_from_world(arm))
    model = self_provider.model if self_provider is not None else None
    return ExperimentResult(config, arm, keys, results, obstacles, T_world_base, time.perf_counter() - started, model)
