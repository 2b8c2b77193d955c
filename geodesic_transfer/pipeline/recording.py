"""Log an experiment's stages to ``DIR/recording.rrd`` through the one Rerun module.

Human skeleton and hand path (motions), key poses and IK solutions, the robot's URDF visual
meshes (:func:`~geodesic_transfer.visualization.meshes.robot_link_meshes`) moving along every
variant's trajectory with their collision capsules and boxes, obstacles, hand paths, per-step
distances, joint-limit margins and barrier values, solver energies per iteration and the
scores table.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from geodesic_transfer.collision.obstacles import drawing_shapes
from geodesic_transfer.collision.other_arm import link_transforms_with_other_arm
from geodesic_transfer.collision.robot_geometry import BoxShape, CapsuleShape, body_parts
from geodesic_transfer.human import world_arm_points
from geodesic_transfer.visualization.entities import EXECUTABLE_TIME
from geodesic_transfer.visualization.meshes import robot_link_meshes
from geodesic_transfer.visualization.rerun_log import RunRecorder


def record_experiment(result, out_dir: Path, *, enabled: bool = True) -> Path | None:
    arm = result.arm
    T_wb = result.T_world_base
    with RunRecorder(out_dir, recording_name=result.config.name, enabled=enabled) as rec:
        _log_human(rec, result)
        keys = result.keys
        if keys.hand_reference is not None:
            rec.log_mapped_hand_path(result.in_world(keys.hand_reference))
        if keys.hand_targets is not None:
            targets = result.in_world(keys.hand_targets)
            reached = result.in_world(arm.link_pose(keys.q)[:, :3, 3])
            rec.log_keyposes_robot(targets)
            for i in range(len(keys.q)):
                rec.log_ik(i, targets[i], reached[i])
        _log_obstacles(rec, result.obstacles)
        meshes = robot_link_meshes(arm)
        capsules, boxes = _collision_bodies(arm, result.collision_model)
        moving = set(arm.moving_links())
        for name, v in result.variants.items():
            if meshes:
                rec.log_robot_meshes(name, meshes, tinted=[n for n in meshes if n in moving])
            if capsules:
                rec.log_link_capsules(name, capsules, color=(*rec.variant_color(name)[:3], 90))
            if boxes:
                rec.log_link_boxes(name, boxes)
            # (T, L, 4, 4); the held other arm where the collision model puts it
            T = link_transforms_with_other_arm(arm, v.q, result.config.robot.other_arm)
            T_world = (T_wb @ T).numpy()
            links = [n for n in arm.link_names if n in meshes or n in capsules or n in boxes]
            times = v.times.numpy()
            rec.log_robot_trajectory(name, times, {n: T_world[:, arm.link_index(n)] for n in links})
            rec.log_robot_hand_path(name, result.in_world(v.series["hand"]))
            for key, log in (
                ("min_self_distance", rec.log_min_self_distance),
                ("min_obstacle_distance", rec.log_min_obstacle_distance),
            ):
                values = v.series[key].numpy()
                if np.isfinite(values).all():  # inf: no such regions in this scene
                    log(name, times, values)
            margins = v.series["joint_margin"].numpy()
            rec.log_joint_margins(name, times, {j: margins[:, i] for i, j in enumerate(arm.joint_names)})
            if "barrier" in v.series:
                rec.log_barriers(name, times, {k: x.numpy() for k, x in v.series["barrier"].items()})
            if v.timings is not None and v.timings.executable is not None:
                _log_executable(rec, result, name, v.timings, links)
            if v.energy_history is not None:
                rec.log_solver_energy(name, total_energy(v.energy_history).numpy())
        rec.log_scores({name: v.scores for name, v in result.variants.items()})
    return rec.path if enabled else None


def _log_executable(rec, result, name: str, timings, links) -> None:
    """The executable trajectory on its own timeline (executable_time): the robot's link poses
    and, per step, the largest velocity, acceleration and torque ratio over the joints."""
    ex, limits, arm = timings.executable, timings.limits, result.arm
    T = link_transforms_with_other_arm(arm, ex.q, result.config.robot.other_arm)
    T_world = (result.T_world_base @ T).numpy()
    rec.log_robot_trajectory(
        name, ex.times.numpy(), {n: T_world[:, arm.link_index(n)] for n in links}, timeline=EXECUTABLE_TIME
    )
    ratios = {
        "velocity_ratio": (ex.qd.abs() / limits.velocity).max(-1).values,
        "acceleration_ratio": (ex.qdd.abs() / limits.acceleration).max(-1).values,
    }
    if bool(torch.isfinite(limits.effort).all()):
        ratios["torque_ratio"] = (ex.torque.abs() / limits.effort).max(-1).values
    rec.log_timing(name, ex.times.numpy(), {k: v.numpy() for k, v in ratios.items()})


def total_energy(history: torch.Tensor) -> torch.Tensor:
    """The summed energy of all geodesics per iteration, (I + 1,), from the solver's history
    (I + 1, G): a geodesic that has stopped (nan from then on) counts with its last energy."""
    filled = history.clone()
    for i in range(1, len(filled)):
        filled[i] = torch.where(torch.isnan(filled[i]), filled[i - 1], filled[i])
    return torch.nansum(filled, dim=-1)


def _collision_bodies(arm, model) -> tuple[dict, dict]:
    """Per link of ``arm`` in ``model`` (the run's collision model): its capsules (a, b,
    radius) and its boxes (center, half_size, rotation), in the link frame."""
    if model is None:
        return {}, {}
    capsules, boxes = {}, {}
    for link, body in model.bodies.items():
        if link not in arm.link_names:
            continue
        parts = body_parts(body)
        caps = [(p.a, p.b, p.radius) for p in parts if isinstance(p, CapsuleShape)]
        cubes = [(p.center, p.half_size, p.rotation) for p in parts if isinstance(p, BoxShape)]
        if caps:
            capsules[link] = caps
        if cubes:
            boxes[link] = cubes
    return capsules, boxes


def _log_obstacles(rec, obstacles: list[dict]) -> None:
    rec.log_obstacles(**drawing_shapes(obstacles))  # it skips kinds without shapes


def _log_human(rec, result) -> None:
    info = result.keys.info
    motion = info.get("motion")
    if motion is None:
        return
    side = result.config.scene.motion.arm
    points = world_arm_points(motion, side)
    order = ("shoulder", "elbow", "wrist", "tcp")
    skeleton = np.stack([np.asarray(points[k]) for k in order], 1)  # (T, 4, 3)
    times = np.asarray(motion.timestamps) - float(motion.timestamps[0])
    rec.log_human_skeleton(times, skeleton, labels=list(order))
    rec.log_human_hand_path(np.asarray(points["tcp"]))
    segmentation = info.get("segmentation")
    if segmentation is not None:
        frames = list(segmentation.boundaries)
        labels = [f"t = {times[f]:.2f} s" for f in frames]
        rec.log_segment_boundaries(np.asarray(points["tcp"])[frames], labels=labels)
