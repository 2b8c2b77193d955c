"""How far a timed trajectory is from its robot's limits.

For samples (T, d) of qd, qdd and tau = M(q) qdd + C(q, qd) qd + g(q):

    velocity_limit_ratio     = max_t,i |qd_i(t)| / v_max,i
    acceleration_limit_ratio = max_t,i |qdd_i(t)| / a_max,i
    torque_limit_ratio       = max_t,i |tau_i(t)| / tau_max,i

A ratio <= 1 means the limit holds at every sample; 6.0 means six times the limit.
"""

from __future__ import annotations

import torch

from geodesic_transfer.timing.limits import DynamicLimits

RATIO_NAMES = ("velocity_limit_ratio", "acceleration_limit_ratio", "torque_limit_ratio")


def limit_ratios(qd: torch.Tensor, qdd: torch.Tensor, torque: torch.Tensor, limits: DynamicLimits) -> dict:
    """The three ratios (floats, rounded to 1e-4) of samples qd, qdd, torque (T, d); the torque
    ratio is None where torques are not constrained (``effort_limits: ignore``)."""
    effort = limits.effort
    values = (
        (qd.abs() / limits.velocity).max(),
        (qdd.abs() / limits.acceleration).max(),
        (torque.abs() / effort).max() if bool(torch.isfinite(effort).all()) else None,
    )
    return {n: None if v is None else round(float(v), 4) for n, v in zip(RATIO_NAMES, values, strict=True)}


def is_executable(ratios: dict, tolerance: float = 1e-3) -> bool:
    """Whether every ratio given is <= 1 + tolerance."""
    return all(v is None or v <= 1.0 + tolerance for v in ratios.values())
