"""Both arms of a two-handed motion as one geodesic per segment: the joint transfer of
``transfer --arm both`` (``--sequential``: one arm after the other, :mod:`.transfer`).

1. Each arm's motion is segmented on its own; the key frames are the union of both arms'
   boundaries, so that every geodesic spans both arms between common key times.
2. Both hands are retargeted at those frames (each arm's IK and key clearance as in a
   one-arm run), and the two key configurations are joined into the 16 joints of the
   :class:`~geodesic_transfer.robot.two_arms.TwoArmModel`.
3. Each variant's metric is built on the two-arm model: M(q) block-diagonal, the joint limits
   of both arms, the self-collision regions of both arms (against the torso, head and platform
   and, with both bodies moving, between the two arms) and the obstacles of both; all
   segments are solved as one batch and certified on dense samples of the joint model.

The result keeps one-arm views (``right``, ``left``: each arm's part of the joint trajectory,
scored with that arm's key poses and human hand path) beside the joint trajectory and its
scores; a view's self-collision score and certificate are the joint model's.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Literal

import torch

from geodesic_transfer.collision.obstacles import base_from_world
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider, share_evaluation
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.config.experiment import ExperimentConfig
from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.evaluation.scores import SegmentStarts, SolveInfo, Trajectory, score_trajectory
from geodesic_transfer.geodesics.bvp import SolverSettings
from geodesic_transfer.pipeline.executable import time_variant
from geodesic_transfer.pipeline.experiment import (
    ExperimentResult,
    RunSettings,
    VariantResult,
    build_arm,
    build_providers,
    prepare_scene,
    run_variant,
    solver_settings,
)
from geodesic_transfer.pipeline.keys import motion_keys, motion_segmentation, scene_motion
from geodesic_transfer.progress import GeodesicProgress
from geodesic_transfer.robot.registry import has_collision_model
from geodesic_transfer.robot.two_arms import ARM_ORDER, TwoArmModel
from geodesic_transfer.scene import KeyConfigurations, Scene

NOTE = (
    "Both arms were solved together: one geodesic per segment of the 16-joint two-arm model, "
    "between the union of both arms' key times, with the arm-arm capsule pairs as barrier "
    "regions (both bodies moving). The joint scores and certificate cover the joint limits, "
    "the self-collision regions of both arms (arm-arm included) and the obstacles."
)


@dataclass(frozen=True)
class TwoArmResult:
    """A joint transfer: the two-arm ``scene`` (its arm the TwoArmModel, its keys the joined
    key configurations), the joint ``variants`` (trajectories (T, 16) and joint scores), the
    one-arm ``views`` (ExperimentResult per side, as a one-arm run writes them), the
    ``report`` (``two_arms.json``) and the seconds the whole run took."""

    scene: Scene
    variants: dict[str, VariantResult]
    views: dict[str, ExperimentResult]
    report: dict
    seconds: float

    @property
    def model(self) -> TwoArmModel:
        assert isinstance(self.scene.arm, TwoArmModel)
        return self.scene.arm

    def uncertified(self) -> dict[str, str]:
        return self.views[ARM_ORDER[0]].uncertified()


def split_config(config: ExperimentConfig) -> dict[str, ExperimentConfig]:
    """The one-arm configs of an experiment of both arms (``robot.arm: both``, start and goal
    of 16 joints each: the right arm's 8, then the left arm's)."""
    start, goal = config.scene.start, config.scene.goal
    assert start is not None and goal is not None and start.joints is not None and goal.joints is not None
    out: dict[str, ExperimentConfig] = {}
    for k in range(2):
        side: Literal["right", "left"] = "right" if k == 0 else "left"
        part = slice(8 * k, 8 * (k + 1))
        scene = replace(
            config.scene,
            start=replace(start, joints=list(start.joints[part])),
            goal=replace(goal, joints=list(goal.joints[part])),
        )
        out[side] = replace(config, name=f"{config.name}_{side}", robot=replace(config.robot, arm=side), scene=scene)
    return out


def _same_setup(configs: dict[str, ExperimentConfig]) -> None:
    right, left = configs["right"], configs["left"]
    checks = (
        ("robot.name", right.robot.name, left.robot.name),
        ("robot.torso_height", right.robot.torso_height, left.robot.torso_height),
        ("variants", list(right.variants), list(left.variants)),
        ("scene.obstacles", right.scene.obstacles, left.scene.obstacles),
        ("solver", right.solver, left.solver),
    )
    for field, a, b in checks:
        if a != b:
            raise ConfigFileError(
                f"{field}: the two arms of a joint transfer need the same value (right {a}, left {b})."
            )
    motion_a, motion_b = right.scene.motion, left.scene.motion
    if (motion_a is None) != (motion_b is None):
        raise ConfigFileError("scene.motion: give a motion for both arms or for neither.")
    if motion_a is not None and motion_b is not None:
        if (motion_a.file, motion_a.start_frame, motion_a.end_frame) != (
            motion_b.file,
            motion_b.start_frame,
            motion_b.end_frame,
        ):
            raise ConfigFileError("scene.motion: both arms of a joint transfer follow one motion and its frames.")
    for config in (right, left):
        if config.robot.other_arm is not None:
            raise ConfigFileError(
                "robot.other_arm: a joint transfer moves both arms; drop other_arm (or use --sequential)."
            )


def side_scenes(configs: dict[str, ExperimentConfig], log: Callable[[str], None]) -> dict[str, Scene]:
    """Each arm's one-arm scene, its keys at the union of both arms' key frames (a motion) or
    its own start and goal (a single geodesic: both arms move between their ends at once)."""
    first = configs[ARM_ORDER[0]]
    if first.scene.motion is None:
        return {side: prepare_scene(configs[side], log=log) for side in ARM_ORDER}
    motion_path = first.existing_motion_path()
    assert motion_path is not None, "a motion scene resolves its motion when the config loads"
    motion = scene_motion(first, motion_path)
    segmentations = {side: motion_segmentation(configs[side], motion) for side in ARM_ORDER}
    boundaries = sorted({b for s in segmentations.values() for b in s.boundaries})
    scenes = {}
    for side in ARM_ORDER:
        config = configs[side]
        arm = build_arm(config)
        obstacles = [o.to_mapping() for o in config.scene.obstacles]
        self_provider, obstacle_provider, mesh = build_providers(arm, config, obstacles)
        log(f"[{config.name}] retargeting {motion_path.name} ({side} arm) at {len(boundaries)} common key frames")
        keys = motion_keys(
            arm,
            config,
            motion_path,
            (self_provider, obstacle_provider),
            boundaries=boundaries,
            segmentation=segmentations[side],
        )
        scenes[side] = Scene(
            arm=arm,
            keys=keys,
            obstacles=obstacles,
            self_provider=self_provider,
            obstacle_provider=obstacle_provider,
            mesh_checker=mesh,
            mesh_stride=config.evaluation.mesh_check_stride,
            motion_path=motion_path,
        )
    return scenes


def joint_scene(scenes: dict[str, Scene]) -> Scene:
    """The two-arm scene of two one-arm scenes with common key times: the TwoArmModel, the
    joined key configurations (no hand targets: each view scores its own hand), the
    providers of both arms on the joint model. A joint key in arm-arm contact is bad input."""
    right, left = (scenes[side] for side in ARM_ORDER)
    model = TwoArmModel(right.arm, left.arm)
    keys_r, keys_l = right.key_configurations, left.key_configurations
    if keys_r.times.shape != keys_l.times.shape or not torch.allclose(keys_r.times, keys_l.times):
        raise ConfigFileError(
            "scene: the two arms' key times differ; a joint transfer needs one motion (or one "
            "scene.duration) for both arms."
        )
    q = model.join(keys_r.q, keys_l.q)
    self_provider = obstacle_provider = None
    if has_collision_model(model.robot):
        collision = right.self_provider.model if right.self_provider is not None else load_collision_model()
        self_provider = SelfCollisionProvider(model, collision)
        obstacle_provider = ObstacleProvider(model, collision, right.obstacles) if right.obstacles else None
        share_evaluation(self_provider, obstacle_provider)
        with torch.no_grad():
            d = self_provider.distances(q).distance
        if bool((d <= 0).any()):
            k, r = (int(v) for v in torch.nonzero(d <= 0)[0])
            raise ConfigFileError(
                f"scene: key configuration {k} of the two arms is in self-collision "
                f"({self_provider.region_names[r]}, distance {float(d[k, r]):.4g} m); the retargeted hands "
                "bring the arms together there: choose other frames (scene.motion.start_frame / end_frame) "
                "or transfer the arms one after the other (--sequential)."
            )
    keys = KeyConfigurations(q, keys_r.times, None, keys_r.rate)
    return Scene(
        arm=model,
        keys=keys,
        obstacles=right.obstacles,
        self_provider=self_provider,
        obstacle_provider=obstacle_provider,
        motion_path=right.motion_path,
    )


def arm_arm_regions(scene: Scene) -> torch.Tensor:
    """The columns (indices) of the joint self-collision provider that pair the two arms."""
    model, provider = scene.arm, scene.self_provider
    if provider is None or not isinstance(model, TwoArmModel):
        return torch.zeros(0, dtype=torch.long)
    sides = [
        (model.arm_of_link(model.link_names[a]), None if b < 0 else model.arm_of_link(model.link_names[b]))
        for a, b in zip(provider.link_a.tolist(), provider.link_b.tolist(), strict=True)
    ]
    return torch.tensor([r for r, (a, b) in enumerate(sides) if b is not None and a != b], dtype=torch.long)


def arm_arm_scores(scene: Scene, q: torch.Tensor) -> dict:
    """The percentage of samples of q (T, 16) with arm-arm contact and the smallest arm-arm
    distance (m)."""
    columns = arm_arm_regions(scene)
    if scene.self_provider is None or not len(columns):
        return {"arm_arm_collision_pct": None, "arm_arm_min_distance_m": None}
    with torch.no_grad():
        d = scene.self_provider.signed_distances(q).index_select(1, columns)
    return {
        "arm_arm_collision_pct": round(100.0 * float((d.min(-1).values <= 0).double().mean()), 2),
        "arm_arm_min_distance_m": round(float(d.min()), 5),
    }


def _view(name: str, joint: VariantResult, scene: Scene, side: str, model: TwoArmModel) -> VariantResult:
    """One arm's part of a joint variant, scored with that arm's keys and hand path; the
    self-collision score and the certificate are the joint model's."""
    part = slice(0, model.split) if side == ARM_ORDER[0] else slice(model.split, model.dof)
    q, qd = joint.q[:, part], joint.qd[:, part]
    starts = None
    if joint.segment_starts is not None:
        starts = SegmentStarts(joint.segment_starts.index, joint.segment_starts.velocity[:, part])
    scores, series = score_trajectory(
        Trajectory(joint.times, q, qd, starts),
        scene,
        SolveInfo(joint.scores["geodesics"], joint.scores["certified"], joint.scores["solve_seconds"]),
    )
    for key in ("self_collision_pct", "min_distance_m", "certified", "solve_seconds"):
        scores[key] = joint.scores[key]
    scores.update({k: v for k, v in joint.scores.items() if k.startswith("arm_arm_")})
    scores["solved_with"] = "both arms"
    control_points = None if joint.control_points is None else joint.control_points[..., part]
    return replace(
        joint, q=q, qd=qd, scores=scores, series=series, control_points=control_points, segment_starts=starts
    )


def run_two_arms(
    configs: dict[str, ExperimentConfig], *, log: Callable[[str], None] = print, progress: bool = False
) -> TwoArmResult:
    """The joint transfer of ``configs`` (``{'right': ..., 'left': ...}``, one motion or one
    scene for both arms; see the module docstring). Writes nothing."""
    started = time.perf_counter()
    _same_setup(configs)
    scenes = side_scenes(configs, log)
    scene = joint_scene(scenes)
    model = scene.arm
    assert isinstance(model, TwoArmModel)
    first = configs[ARM_ORDER[0]]
    name = first.name.removesuffix("_right")
    log(
        f"[{name}] both arms: {scene.num_geodesics} geodesic(s) of {model.dof} joints, {len(first.variants)} variant(s)"
    )
    solver: SolverSettings = solver_settings(first)
    solved = sum(v.metric != "collision_ik" for v in first.variants.values())
    tracker = GeodesicProgress(name, scene.num_geodesics * solved, enabled=progress)
    log = tracker.logging(log)
    settings = RunSettings(solver, None, tracker)
    variants: dict[str, VariantResult] = {}
    views: dict[str, dict[str, VariantResult]] = {side: {} for side in ARM_ORDER}
    for variant_name, variant in first.variants.items():
        if variant.metric == "collision_ik":
            raise ConfigFileError(
                f"variants.{variant_name}: CollisionIK tracks one hand; transfer the arms one after the "
                "other (--sequential) or drop the variant."
            )
        initial = None if variant.initial_guess is None else variants[variant.initial_guess].control_points
        result = run_variant(variant_name, variant, scene, settings, initial_control_points=initial)
        result = replace(result, scores={**result.scores, **arm_arm_scores(scene, result.q)})
        variants[variant_name] = result
        sc = result.scores
        log(
            f"[{name}] {variant_name} (both arms): joint limits {sc['joint_limit_violation_pct']}%, self "
            f"{sc['self_collision_pct']}% (arm-arm {sc['arm_arm_collision_pct']}%), obstacle "
            f"{sc['obstacle_collision_pct']}%, certified {'yes' if sc['certified'] else 'NO'} ({sc['solve_seconds']} s)"
        )
        for side in ARM_ORDER:
            view = _view(variant_name, result, scenes[side], side, model)
            config = replace(configs[side], timing="human")  # each arm retimed alone would drift apart
            timings = time_variant(scenes[side].arm, config, scenes[side].key_configurations, view, log=log)
            views[side][variant_name] = replace(view, scores={**view.scores, **timings.scores}, timings=timings)
    tracker.close()
    seconds = time.perf_counter() - started
    results = {
        side: ExperimentResult(
            replace(configs[side], timing="human"),
            scenes[side],
            views[side],
            torch.linalg.inv(base_from_world(scenes[side].arm)),
            seconds,
        )
        for side in ARM_ORDER
    }
    return TwoArmResult(scene, variants, results, joint_report(scene, variants), seconds)


REPORT_KEYS = (
    "certified",
    "joint_limit_violation_pct",
    "self_collision_pct",
    "arm_arm_collision_pct",
    "arm_arm_min_distance_m",
    "obstacle_collision_pct",
    "min_distance_m",
    "length_kinetic",
    "geodesics",
    "solve_seconds",
)


def joint_report(scene: Scene, variants: dict[str, VariantResult]) -> dict:
    """``two_arms.json`` of a joint transfer: per variant the joint certificate and scores."""
    model = scene.arm
    return {
        "note": NOTE,
        "mode": "joint",
        "dof": model.dof,
        "joints": list(model.joint_names),
        "key_times_s": [round(float(t), 6) for t in scene.key_configurations.times],
        "self_collision_regions": 0 if scene.self_provider is None else scene.self_provider.num_regions,
        "arm_arm_regions": int(len(arm_arm_regions(scene))),
        "variants": {
            name: {
                **{k: result.scores.get(k) for k in REPORT_KEYS},
                "instants": len(result.times),
                "reasons": sorted(set(result.reasons)),
            }
            for name, result in variants.items()
        },
    }
