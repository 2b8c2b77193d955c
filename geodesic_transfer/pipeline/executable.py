"""The two timings of a variant's path: the human's, and the executable one (TOPP-RA within the
robot's limits, :mod:`geodesic_transfer.timing`), with their scores.

``timing`` (YAML / ``--timing``): ``human`` keeps the human's timing only (no retiming),
``limits`` writes the executable trajectory only, ``both`` (default) writes both. The scores
of the human timing (its duration and velocity, acceleration and torque ratios) are always
computed: they say whether the human timing is executable. Within a geodesic the human-timed
qdd is the spline's; at the boundaries its velocity jumps, which no finite acceleration
gives (the executable trajectory stops there instead).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from geodesic_transfer.errors import ConfigFileError, SolverError, TimingError
from geodesic_transfer.geodesics.spline import CubicSpline
from geodesic_transfer.geodesics.timing import time_parameterize
from geodesic_transfer.robot.inverse_dynamics import InverseDynamics
from geodesic_transfer.timing import DynamicLimits, ExecutableTrajectory, is_executable, limit_ratios, limits_for
from geodesic_transfer.timing.retime import retime_geodesics

TIMINGS = ("human", "limits", "both")
EXECUTABLE_SUFFIX = "_executable"  # trajectory_<variant>_executable.npz / .csv


@dataclass(frozen=True)
class Timings:
    """Both timings of one variant: the executable trajectory (None for ``timing: human`` and
    for CollisionIK, which has no path to retime), the geodesics' knots (G, K+2, d) (None for
    CollisionIK), the human timing's qdd and torque (T, d), the limits and the scores."""

    executable: ExecutableTrajectory | None
    knots: torch.Tensor | None
    human_qdd: torch.Tensor
    human_torque: torch.Tensor
    limits: DynamicLimits
    scores: dict


def limits_from_config(arm, config) -> DynamicLimits:
    """The :class:`DynamicLimits` of ``config.robot`` (its acceleration, effort and gravity
    settings); a refused limit is bad input of that section."""
    robot = config.robot
    try:
        return limits_for(arm, robot.acceleration_limits, effort=robot.effort_limits, gravity=robot.gravity)
    except TimingError as error:
        raise ConfigFileError(f"robot: {error}") from None


def geodesic_knots(keys_q: torch.Tensor, control_points: torch.Tensor) -> torch.Tensor:
    """Knots (G, K+2, d) of the geodesics between consecutive key configurations (G+1, d)."""
    return torch.cat([keys_q[:-1, None], control_points, keys_q[1:, None]], 1)


def _human_qdd(knots: torch.Tensor, key_times: torch.Tensor, rate: float) -> torch.Tensor:
    """qdd of the human timing at its samples (the layout of ``experiment._concatenate``)."""
    spline = CubicSpline(knots[:, 0], knots[:, -1], knots[:, 1:-1])
    durations = torch.diff(key_times)
    parts = []
    for g in range(len(durations)):
        timed = time_parameterize(spline.problem(g), float(durations[g]), rate)
        parts.append(timed.accelerations[0, 0 if g == 0 else 1 :])
    return torch.cat(parts)


def time_variant(arm, config, keys, result, log=print) -> Timings:
    """Both timings of a solved variant (``result``: a VariantResult) under ``config``."""
    limits = limits_from_config(arm, config)
    dynamics = InverseDynamics(arm, limits.gravity)
    with torch.no_grad():
        if result.control_points is None:  # CollisionIK: one sampled trajectory, no geodesics
            knots = None
            qdd = torch.gradient(result.qd, spacing=(result.times,), dim=0)[0]
        else:
            knots = geodesic_knots(keys.q, result.control_points)
            qdd = _human_qdd(knots, keys.times, keys.rate)
        torque = dynamics(result.q, result.qd, qdd)
    human = limit_ratios(result.qd, qdd, torque, limits)
    if result.segment_starts is not None and len(result.segment_starts.index):  # its start velocities
        human["velocity_limit_ratio"] = result.scores["velocity_limit_ratio"]
    duration = float(keys.times[-1])
    scores = {
        "human_duration_s": round(duration, 4),
        "acceleration_limit_ratio": human["acceleration_limit_ratio"],
        "torque_limit_ratio": human["torque_limit_ratio"],
        "human_timing_executable": is_executable(human),
    }
    executable = None
    if config.timing != "human" and knots is not None:
        try:
            executable = retime_geodesics(arm, knots, limits, keys.rate)
        except SolverError as error:
            raise SolverError(f"variant '{result.name}': retiming: {error}") from None
        ratios = limit_ratios(executable.qd, executable.qdd, executable.torque, limits)
        scores.update(
            executable_duration_s=round(executable.duration, 4),
            duration_ratio=round(executable.duration / duration, 4) if duration > 0 else None,
            **{f"executable_{k}": v for k, v in ratios.items()},
            retime_seconds=round(sum(executable.retime_seconds), 3),
        )
    return Timings(executable, knots, qdd, torque, limits, scores)


def not_executable_message(experiment: str, variant: str, arm_name: str, scores: dict) -> str | None:
    """A plain sentence when the human timing exceeds a limit (None when it does not)."""
    if scores.get("human_timing_executable", True):
        return None
    parts = [
        f"{what} {scores[key]:.2f}x"
        for what, key in (
            ("velocity", "velocity_limit_ratio"),
            ("acceleration", "acceleration_limit_ratio"),
            ("torque", "torque_limit_ratio"),
        )
        if scores.get(key) is not None and scores[key] > 1.0
    ]
    text = (
        f"[{experiment}] {variant}: the human-timed trajectory is NOT executable on {arm_name}: "
        + ", ".join(parts)
        + " the limits"
    )
    if scores.get("executable_duration_s") is not None:
        text += (
            f"; the executable trajectory takes {scores['executable_duration_s']:.2f} s "
            f"({scores['duration_ratio']:.2f}x the human's {scores['human_duration_s']:.2f} s)"
        )
    return text + "."
