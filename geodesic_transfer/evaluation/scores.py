"""Scores of an executed trajectory, sampled at the motion's rate (paper Sec. VI).

For samples q_t (T, d) at times t (T,):

* ``joint_limit_violation_pct``: % of samples with any joint beyond its limit;
* ``self_collision_pct`` / ``obstacle_collision_pct``: % with any capsule distance < 0 (self:
  null for a robot without a self-collision model);
* ``mesh_collision_pct``: % of the checked samples colliding on the original meshes;
* ``length_kinetic``: l_M = integral of sqrt(qd^T M(q) qd) dt by the trapezoid rule (M alone,
  whatever the variant);
* ``min_distance_m``: smallest self or obstacle capsule distance;
* ``velocity_limit_ratio``: max_t,i |qd_i| / vmax_i (URDF limits);
* ``keypose_error_m``: max hand position error at the key poses;
* ``hand_path_deviation_m``: mean over t of |hand(t) - human(t)|, the scaled human hand at the
  same time (time-aligned: not the distance to the nearest point of the human path);
* ``geodesics``, ``certified``, ``solve_seconds``: from the solver.

Beside the M variant of the same run (:func:`compare_to_kinetic`, when the run has one):

* ``length_ratio_to_kinetic``: l_M / l_M of M's geodesics;
* ``hand_deviation_ratio_to_kinetic``: hand_path_deviation_m / M's;
* ``joint_deviation_from_kinetic_rad``: max over joints i of the mean over t of
  |q_i(t) - q_M,i(t)|, on the samples where M's path is inside every joint limit and free of
  collision (where a region-avoiding path has no reason to leave M's).

A trajectory of several geodesics has a velocity jump at each boundary sample (each is timed
on its own); its qd row holds the previous segment's end velocity and :class:`SegmentStarts`
the next one's start velocity, which the velocity ratio and the length's next interval use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from geodesic_transfer.geodesics.timing import interpolate
from geodesic_transfer.metrics.task_space import signed_distances
from geodesic_transfer.scene import KeyConfigurations, Scene


@dataclass(frozen=True)
class SegmentStarts:
    """Where segments of an executed trajectory start: the boundary sample indices (S,) and
    the velocities (S, d) the segments start with there."""

    index: torch.Tensor
    velocity: torch.Tensor


SCORE_KEYS = (
    "joint_limit_violation_pct",
    "self_collision_pct",
    "obstacle_collision_pct",
    "length_kinetic",
    "mesh_collision_pct",
    "min_distance_m",
    "velocity_limit_ratio",
    "keypose_error_m",
    "hand_path_deviation_m",
    "geodesics",
    "certified",
    "solve_seconds",
)
COMPARISON_KEYS = ("length_ratio_to_kinetic", "hand_deviation_ratio_to_kinetic", "joint_deviation_from_kinetic_rad")


def _distances(provider, q: torch.Tensor) -> torch.Tensor:
    """Signed distances (T, R) of a distance provider (the distance-only query if it has one)."""
    if provider is None or not provider.num_regions:
        return q.new_zeros(len(q), 0)
    return signed_distances(provider, q)


def _pct(mask: torch.Tensor) -> float:
    return round(100.0 * float(mask.double().mean()), 2) if mask.numel() else 0.0


@dataclass(frozen=True)
class Trajectory:
    """An executed trajectory: samples q (T, d) and qd (T, d) at times (T,) s, and where its
    segments start (None: one segment, or a path without geodesics)."""

    times: torch.Tensor
    q: torch.Tensor
    qd: torch.Tensor
    segment_starts: SegmentStarts | None = None


@dataclass(frozen=True)
class SolveInfo:
    """What the solver says of a trajectory: its number of geodesics, whether it is certified
    and the seconds it took (solve and timing)."""

    geodesics: int = 1
    certified: bool = False
    seconds: float = 0.0


def points_at(times: torch.Tensor, xp: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Piecewise-linear interpolation of points (N, 3) given at times xp (N,) -> (T, 3)."""
    return torch.stack([interpolate(times, xp, points[:, i]) for i in range(points.shape[1])], -1)


def hand_reference_on(times: torch.Tensor, keys: KeyConfigurations | None) -> torch.Tensor | None:
    """The scaled human hand path of ``keys`` at ``times`` (T,) -> (T, 3) (None without one)."""
    if keys is None or keys.hand_reference is None or keys.reference_times is None:
        return None
    return points_at(times, keys.reference_times, keys.hand_reference)


def score_trajectory(trajectory: Trajectory, scene: Scene, solve_info: SolveInfo = SolveInfo()) -> tuple[dict, dict]:
    """Scores (dict of SCORE_KEYS) and per-sample series (for plots and logging) of
    ``trajectory`` in ``scene``: its arm, regions and mesh check; the key poses at the samples
    nearest the key times, the human hand path at the samples' times."""
    arm, times, q, qd = scene.arm, trajectory.times, trajectory.q, trajectory.qd
    self_provider, obstacle_provider = scene.self_provider, scene.obstacle_provider
    segment_starts = trajectory.segment_starts
    keys = scene.keys
    keypose_indices = keypose_targets = None
    if keys is not None and keys.hand_targets is not None:
        keypose_indices = [int(torch.argmin((times - t).abs())) for t in keys.times]
        keypose_targets = keys.hand_targets
    hand_reference = hand_reference_on(times, keys)
    with torch.no_grad():
        lower, upper = arm.lower.to(q), arm.upper.to(q)
        margins = torch.minimum(q - lower, upper - q)  # (T, d)
        beyond = (margins < 0).any(-1)
        series = {"joint_margin": margins}
        d_self = _distances(self_provider, q)
        d_obst = _distances(obstacle_provider, q)
        min_self = d_self.min(-1).values if d_self.shape[-1] else torch.full((len(q),), math.inf, dtype=q.dtype)
        min_obst = d_obst.min(-1).values if d_obst.shape[-1] else torch.full((len(q),), math.inf, dtype=q.dtype)
        series["min_self_distance"] = min_self
        series["min_obstacle_distance"] = min_obst
        M = arm.mass_matrix(q)
        speed = torch.sqrt(torch.clamp(torch.einsum("ti,tij,tj->t", qd, M, qd), min=0.0))
        left = speed[:-1].clone()  # the speed each interval starts with
        velocities = qd
        if segment_starts is not None and len(segment_starts.index):
            i, v = segment_starts.index, segment_starts.velocity.to(q)
            start_speed = torch.sqrt(torch.clamp(torch.einsum("si,sij,sj->s", v, M[i], v), min=0.0))
            inner = i < len(q) - 1
            left[i[inner]] = start_speed[inner]
            velocities = torch.cat([qd, v])
        length = float((0.5 * (left + speed[1:]) * torch.diff(times)).sum())
        ratio = float((velocities.abs() / arm.velocity_limits.to(q)).max())
        hand = arm.link_pose(q)[:, :3, 3]
        series["hand"] = hand
        keypose_error = float("nan")
        if keypose_indices is not None and keypose_targets is not None:
            keypose_error = float(torch.linalg.norm(hand[list(keypose_indices)] - keypose_targets, dim=-1).max())
        deviation = float("nan")
        if hand_reference is not None:
            n = min(len(hand_reference), len(hand))
            deviation = float(torch.linalg.norm(hand[:n] - hand_reference[:n], dim=-1).mean())
    mesh_pct = float("nan")
    if scene.mesh_checker is not None:
        sub = q[:: scene.mesh_stride]
        result = scene.mesh_checker.check(sub, distances=False)
        mesh_pct = round(100.0 * result.collision_fraction, 2)
    min_distance = float(torch.minimum(min_self, min_obst).min())
    scores = {
        "joint_limit_violation_pct": _pct(beyond),
        # without a self-collision model (robots other than ARMAR-6) nothing was measured
        "self_collision_pct": _pct(min_self < 0) if self_provider is not None else None,
        "obstacle_collision_pct": _pct(min_obst < 0),
        "length_kinetic": round(length, 4),
        "mesh_collision_pct": mesh_pct,
        "min_distance_m": round(min_distance, 5) if math.isfinite(min_distance) else None,
        "velocity_limit_ratio": round(ratio, 4),
        "keypose_error_m": round(keypose_error, 5) if math.isfinite(keypose_error) else None,
        "hand_path_deviation_m": round(deviation, 5) if math.isfinite(deviation) else None,
        "geodesics": int(solve_info.geodesics),
        "certified": bool(solve_info.certified),
        "solve_seconds": round(float(solve_info.seconds), 3),
    }
    if not math.isfinite(mesh_pct):
        scores["mesh_collision_pct"] = None
    return scores, series


def kinetic_free_samples(series: dict) -> torch.Tensor:
    """Samples (T,) bool where a path is inside every joint limit and free of self and
    obstacle collision, from the series of :func:`score_trajectory`."""
    return (
        (series["joint_margin"] >= 0).all(-1)
        & (series["min_self_distance"] >= 0)
        & (series["min_obstacle_distance"] >= 0)
    )


def compare_to_kinetic(scores: dict, q: torch.Tensor, kinetic_scores: dict, kinetic_q: torch.Tensor, free) -> dict:
    """The :data:`COMPARISON_KEYS` of a variant (scores, samples q (T, d)) against the M
    variant of the same run, on M's collision-free samples ``free`` (T,) bool."""

    def ratio(key):
        a, b = scores.get(key), kinetic_scores.get(key)
        return round(a / b, 4) if a is not None and b and math.isfinite(a) and math.isfinite(b) else None

    deviation = None
    if len(q) == len(kinetic_q) and bool(free.any()):
        deviation = round(float((q - kinetic_q).abs()[free].mean(0).max()), 5)
    return {
        "length_ratio_to_kinetic": ratio("length_kinetic"),
        "hand_deviation_ratio_to_kinetic": ratio("hand_path_deviation_m"),
        "joint_deviation_from_kinetic_rad": deviation,
    }
