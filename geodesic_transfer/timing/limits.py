"""The limits a robot's trajectory must respect: joint velocity, acceleration and torque.

* velocity (rad/s, m/s): the URDF ``<limit velocity=...>`` of each arm joint;
* effort (N m, N): the URDF ``<limit effort=...>``; the torque of the inverse dynamics
  tau = M(q) qdd + C(q, qd) qd + g(q) (:mod:`~geodesic_transfer.robot.inverse_dynamics`)
  must stay within +-effort;
* acceleration (rad/s^2, m/s^2): URDF has no such field, so it is a robot setting
  (:data:`DEFAULT_ACCELERATION`, or ``robot.acceleration_limits`` in YAML):

  - Panda: Franka's published joint limits (``ddq_max`` = 15, 7.5, 10, 12.5, 15, 20, 20
    rad/s^2, "Robot and interface specifications" of the Franka Control Interface);
  - ARMAR-6: neither the URDF of the ``armar`` package nor the robot's publications give
    joint accelerations. The default lets each joint reach its URDF velocity limit from rest
    in 0.5 s (1.7104 / 0.5 = 3.42 rad/s^2): a modelling choice, like the limits of the
    continuous joints; the torque limits bound the acceleration as well.
  - any other robot: its entry's ``time_to_full_speed`` (s; :mod:`geodesic_transfer.robot.entry`),
    the same rule (the G1: 0.5 s, its URDF and Unitree's documents give no joint accelerations).

* gravity (m/s^2, URDF root frame): default (0, 0, -9.81).

Every limit must be finite and > 0; a joint without an effort limit in the file is refused
unless torques are not constrained (``effort="ignore"``, then the torque ratio is still
reported). Nothing is clipped silently.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch

from geodesic_transfer.errors import TimingError
from geodesic_transfer.robot.inverse_dynamics import STANDARD_GRAVITY
from geodesic_transfer.robot.registry import ROBOTS

ARMAR6_TIME_TO_FULL_SPEED = 0.5  # s: the default acceleration limit is v_max / this
DEFAULT_ACCELERATION: dict[str, Sequence[float] | None] = {
    "armar6": None,  # v_max / ARMAR6_TIME_TO_FULL_SPEED per joint
    "panda": (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0),
}
EFFORT_CHOICES = ("urdf", "ignore")


@dataclass(frozen=True)
class DynamicLimits:
    """Per-joint limits (d,) each, float64: velocity, acceleration, effort (inf where torques
    are not constrained), and gravity (3,) in the URDF root frame."""

    velocity: torch.Tensor
    acceleration: torch.Tensor
    effort: torch.Tensor
    gravity: tuple[float, float, float] = STANDARD_GRAVITY

    @property
    def constrains_torque(self) -> bool:
        return bool(torch.isfinite(self.effort).all())

    def to_mapping(self) -> dict:
        return {
            "velocity": self.velocity.tolist(),
            "acceleration": self.acceleration.tolist(),
            "effort": [v if math.isfinite(v) else None for v in self.effort.tolist()],
            "gravity": list(self.gravity),
        }


def _positive(values, names: Sequence[str], what: str, how: str) -> torch.Tensor:
    x = torch.as_tensor(values, dtype=torch.float64).reshape(-1)
    if len(x) != len(names):
        raise TimingError(f"{what}: {len(x)} values given for {len(names)} joints ({', '.join(names)}); {how}")
    for name, v in zip(names, x.tolist(), strict=True):
        if not (math.isfinite(v) and v > 0):
            raise TimingError(f"{what} of joint '{name}' is {v}; limits must be finite and > 0. {how}")
    return x


def limits_for(
    arm,
    acceleration: float | Sequence[float] | torch.Tensor | None = None,
    *,
    velocity: Sequence[float] | None = None,
    effort: str | Sequence[float] = "urdf",
    gravity: Sequence[float] = STANDARD_GRAVITY,
) -> DynamicLimits:
    """The :class:`DynamicLimits` of ``arm``: URDF velocity and effort limits (or the given
    ones), ``acceleration`` one number for every joint or one per joint (default
    :data:`DEFAULT_ACCELERATION` of the robot), ``effort="ignore"`` to leave torques free."""
    names = arm.joint_names
    how_v = "give velocity=[...] with one value > 0 per joint."
    if velocity is None:
        missing = [n for n, v in zip(names, arm.velocity_limits.tolist(), strict=True) if not math.isfinite(v)]
        if missing:
            raise TimingError(f"joint(s) {', '.join(missing)} have no velocity limit in the URDF; {how_v}")
        velocity = arm.velocity_limits
    v = _positive(velocity, names, "velocity limit", how_v)
    how_a = "set robot.acceleration_limits (rad/s^2): one number, or one per joint."
    if acceleration is None:
        robot = getattr(arm, "robot", None)
        spec = ROBOTS.get(str(robot))
        if robot in DEFAULT_ACCELERATION:
            default = DEFAULT_ACCELERATION[robot]
            acceleration = v / ARMAR6_TIME_TO_FULL_SPEED if default is None else default
        elif spec is not None and spec.time_to_full_speed is not None:
            acceleration = v / spec.time_to_full_speed
        else:
            raise TimingError(f"robot '{robot}' has no default acceleration limits; {how_a}")
    a = torch.as_tensor(acceleration, dtype=torch.float64).reshape(-1)
    a = _positive(a.expand(len(names)) if len(a) == 1 else a, names, "acceleration limit", how_a)
    how_e = "give them in the URDF (<limit effort=...>), or set robot.effort_limits: ignore to leave torques free."
    if isinstance(effort, str):
        if effort not in EFFORT_CHOICES:
            raise TimingError(
                f"effort must be one of {', '.join(EFFORT_CHOICES)} or one value per joint, got '{effort}'."
            )
        if effort == "ignore":
            e = torch.full((len(names),), math.inf, dtype=torch.float64)
        else:
            given = [j.effort for j in arm.joints]
            missing = [n for n, x in zip(names, given, strict=True) if x is None]
            if missing:
                raise TimingError(f"joint(s) {', '.join(missing)} have no effort limit in the URDF; {how_e}")
            e = _positive(given, names, "effort limit", how_e)
    else:
        e = _positive(effort, names, "effort limit", how_e)
    g = tuple(float(x) for x in gravity)
    if len(g) != 3 or not all(math.isfinite(x) for x in g):
        raise TimingError(f"gravity must be 3 finite numbers (m/s^2, URDF root frame), got {list(gravity)}.")
    return DynamicLimits(v, a, e, g)
