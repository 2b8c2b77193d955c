"""Inverse kinematics of the key poses on the robot: within joint limits, nearest in M.

For each key pose (hand target x*, optionally R*) and the previous key configuration q_prev,
a batch of seeds is driven by Levenberg-Marquardt on

    c_lambda(q) = |x(q) - x*|^2 + w^2 |log(R* R(q)^T)|^2 + lambda (q - q_prev)^T W (q - q_prev),

W = M(q_prev) the robot's kinetic-energy metric (kg m^2; ``nearness_regularization`` adds
eps I, which also holds the light wrist joints in place) and lambda (1/kg) annealed
geometrically from ``nearness_weight`` towards 0, so the seeds first move towards q_prev in the
metric and then settle on the target: the arm is redundant (8 DoF for a 3-D position), and this
picks, among the configurations that reach x*, one near q_prev in M. Steps solve
(A^T A + lambda W + mu I) dq = A^T r - lambda W (q - q_prev) (A, r: Jacobian and residual of the
task rows), are accepted only when they lower c_lambda (mu adapts), and stay in the box
[lower + margin, upper - margin]: a joint at a bound whose step points outwards is frozen for
that step, then the step is clipped. The margin (default 0.02 rad) keeps the configurations
strictly inside the region that the joint-limit barrier metrics of the geodesic solver accept.

Seeds: q_prev, the neutral pose, two perturbations of q_prev and a few uniform samples of the
box (fixed generator: reproducible). With ``nearness_regularization`` eps > 0 every seed
descends twice, once with W = M(q_prev) and once with W = M(q_prev) + eps I: the stronger pull
towards q_prev must not trap a key short of a target that the plain descent reaches. The
result is the seed with the smallest task residual; among seeds within ``equal_residual``
(1 mm) of it, the one nearest to q_prev in M(q_prev) + eps I. A target
that stays further than ``reach_tolerance`` (5 mm) away, or, with an orientation target,
turned more than ``orientation_tolerance`` (5 deg), is out of reach: the closest reachable
configuration is returned and a :class:`ReachabilityWarning` names the key pose and its frame.
The first key pose starts from the neutral pose (default: q = 0 moved into the box).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import torch

from geodesic_transfer.errors import RetargetingError

__all__ = [
    "IKSettings",
    "IKSolution",
    "ReachabilityWarning",
    "RobotKeyConfigurations",
    "neutral_configuration",
    "solve_ik",
    "solve_key_configurations",
]


class ReachabilityWarning(UserWarning):
    """A key pose is out of the robot's reach; the nearest reachable pose was used."""


@dataclass(frozen=True)
class IKSettings:
    """Parameters of :func:`solve_ik` (lengths m, angles rad)."""

    joint_margin: float = 0.02
    max_iterations: int = 60
    tolerance: float = 1e-5  # a seed is done when its task residual is below this ...
    nearness_floor: float = 1e-6  # ... and lambda has dropped below this
    reach_tolerance: float = 5e-3
    orientation_tolerance: float = math.radians(5.0)  # reachable with an orientation target
    equal_residual: float = 1e-3
    random_seeds: int = 4
    perturbed_seeds: int = 2
    perturbation: float = 0.3
    nearness_weight: float = 1.0
    nearness_decay: float = 0.5
    nearness_regularization: float = 0.0  # kg m^2 added to W = M(q_prev) (a config's retarget: 0.01)
    orientation_weight: float = 0.1  # m per rad
    damping: float = 1e-3
    seed: int = 0

    def __post_init__(self):
        for name in (
            "joint_margin",
            "tolerance",
            "reach_tolerance",
            "orientation_tolerance",
            "equal_residual",
            "nearness_weight",
            "orientation_weight",
            "damping",
            "perturbation",
            "nearness_regularization",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value >= 0):
                raise RetargetingError(f"IKSettings.{name} must be a number >= 0, got {value!r}.")
        if not 0 < self.nearness_decay < 1:
            raise RetargetingError(f"IKSettings.nearness_decay must lie in (0, 1), got {self.nearness_decay!r}.")
        for name in ("max_iterations", "random_seeds", "perturbed_seeds"):
            value = getattr(self, name)
            least = 1 if name == "max_iterations" else 0
            if not isinstance(value, int) or value < least:
                raise RetargetingError(f"IKSettings.{name} must be an integer >= {least}, got {value!r}.")


@dataclass(frozen=True)
class IKSolution:
    """One key pose: q (d,), position residual (m), orientation error (rad, nan when not asked),
    M(q_prev)-distance to q_prev (sqrt(kg) m), reachable flag, iterations used."""

    q: torch.Tensor
    residual_m: float
    orientation_error_rad: float
    distance_to_previous: float
    reachable: bool
    iterations: int


@dataclass(frozen=True)
class RobotKeyConfigurations:
    """Robot configurations at the key poses, ready for the geodesic solver.

    ``q`` (G+1, d) rad (m for prismatic joints), inside the limits by ``joint_margin``;
    ``residuals_m`` (G+1,) hand position error; ``orientation_errors_rad`` (G+1,) (nan when
    orientation was not a target); ``reachable`` (G+1,) bool; ``times`` (G+1,) s; ``frames``
    the motion frames; ``joint_names`` the robot arm's joints. Segment g runs from q[g] to
    q[g + 1] over times[g]..times[g + 1] (:meth:`segment_endpoints`).
    """

    q: torch.Tensor
    residuals_m: torch.Tensor
    orientation_errors_rad: torch.Tensor
    reachable: torch.Tensor
    times: torch.Tensor
    frames: tuple[int, ...]
    joint_names: tuple[str, ...]
    robot_arm: str
    joint_margin: float

    @property
    def num_segments(self) -> int:
        return self.q.shape[0] - 1

    @property
    def num_unreachable(self) -> int:
        return int((~self.reachable).sum())

    def segment_endpoints(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(q_start (G, d), q_goal (G, d), durations (G,) s) for ``solve_geodesic``."""
        return self.q[:-1], self.q[1:], self.times[1:] - self.times[:-1]


def neutral_configuration(arm, margin: float = 0.02) -> torch.Tensor:
    """q = 0 moved into [lower + margin, upper - margin], (d,)."""
    lo, hi = _box(arm, margin)
    return torch.clamp(torch.zeros(arm.dof, dtype=torch.float64), lo, hi)


def _box(arm, margin: float) -> tuple[torch.Tensor, torch.Tensor]:
    lo, hi = arm.lower + margin, arm.upper - margin
    if bool((lo >= hi).any()):
        j = int(torch.nonzero(lo >= hi)[0])
        raise RetargetingError(
            f"joint_margin {margin} leaves no room in the limits of joint {arm.joint_names[j]!r} "
            f"[{float(arm.lower[j])}, {float(arm.upper[j])}]; use a smaller margin."
        )
    return lo, hi


def rotation_error(R_target: torch.Tensor, R: torch.Tensor) -> torch.Tensor:
    """log(R* R^T) as an axis-angle vector (B, 3) in the base frame, angle in [0, pi].

    With E = R* R^T = cos(a) I + sin(a) [u]x + (1 - cos(a)) u u^T: away from a = pi the
    vector is a / (2 sin a) * vee(E - E^T); near pi (sin a -> 0, where E - E^T vanishes) the
    axis comes from u u^T = (sym(E) - cos(a) I) / (1 - cos(a)), its largest diagonal entry's
    column, signed like vee(E - E^T)."""
    E = R_target @ R.transpose(-1, -2)
    vee = torch.stack([E[..., 2, 1] - E[..., 1, 2], E[..., 0, 2] - E[..., 2, 0], E[..., 1, 0] - E[..., 0, 1]], -1)
    cos = ((E.diagonal(dim1=-2, dim2=-1).sum(-1) - 1) / 2).clamp(-1.0, 1.0)
    angle = torch.acos(cos)
    sin = torch.sin(angle)
    factor = torch.where(angle > 1e-6, angle / (2 * sin.clamp(min=1e-12)), torch.full_like(angle, 0.5))
    regular = factor[..., None] * vee
    eye = torch.eye(3, dtype=E.dtype, device=E.device)
    uu = (0.5 * (E + E.transpose(-1, -2)) - cos[..., None, None] * eye) / (1 - cos).clamp(min=1e-12)[..., None, None]
    k = uu.diagonal(dim1=-2, dim2=-1).argmax(-1)
    column = torch.gather(uu, -1, k[..., None, None].expand(*uu.shape[:-1], 1))[..., 0]
    axis = column / torch.gather(uu.diagonal(dim1=-2, dim2=-1), -1, k[..., None]).clamp(min=1e-24).sqrt()
    axis = torch.where(((axis * vee).sum(-1) < 0)[..., None], -axis, axis)
    return torch.where((angle > torch.pi - 1e-3)[..., None], angle[..., None] * axis, regular)


class _Task:
    """Residual r(q) and Jacobian A(q) of the task rows for a batch of configurations."""

    def __init__(self, arm, x_target, R_target, weight: float):
        self.arm = arm
        self.x_target = x_target
        self.R_target = R_target
        self.weight = weight
        self.zero = torch.zeros(1, 3, dtype=torch.float64)

    def __call__(self, q: torch.Tensor):
        if self.R_target is None:
            x, Jv = self.arm.point_jacobians(q, [self.arm.end_link], self.zero)
            e = self.x_target - x[:, 0]
            return e, Jv[:, 0], e, None
        J = self.arm.jacobian(q)
        T = self.arm.link_pose(q)
        e = self.x_target - T[:, :3, 3]
        w = rotation_error(self.R_target, T[:, :3, :3])
        r = torch.cat([e, self.weight * w], -1)
        A = torch.cat([J[:, :3], self.weight * J[:, 3:]], 1)
        return r, A, e, w


def _seeds(arm, q_prev, q_neutral, lo, hi, settings: IKSettings) -> torch.Tensor:
    g = torch.Generator().manual_seed(settings.seed)
    seeds = [q_prev, q_neutral]
    if settings.perturbed_seeds:
        noise = torch.randn(settings.perturbed_seeds, arm.dof, generator=g, dtype=torch.float64)
        seeds.extend(q_prev + settings.perturbation * noise)
    if settings.random_seeds:
        u = torch.rand(settings.random_seeds, arm.dof, generator=g, dtype=torch.float64)
        seeds.extend(lo + u * (hi - lo))
    return torch.clamp(torch.stack(seeds), lo, hi)


def solve_ik(
    arm,
    x_target: torch.Tensor,
    q_prev: torch.Tensor,
    *,
    R_target: torch.Tensor | None = None,
    q_neutral: torch.Tensor | None = None,
    settings: IKSettings | None = None,
) -> IKSolution:
    """Hand position ``x_target`` (3,) m (and orientation ``R_target`` (3, 3)) in the base frame
    from ``q_prev`` (d,); see the module docstring. Does not warn (see
    :func:`solve_key_configurations`)."""
    settings = settings or IKSettings()
    lo, hi = _box(arm, settings.joint_margin)
    x_target = _checked(x_target, (3,), "x_target", "the hand position [x, y, z] in m, base frame")
    q_prev = torch.clamp(_checked(q_prev, (arm.dof,), "q_prev", f"a configuration of {arm.name}"), lo, hi)
    q_neutral = (
        neutral_configuration(arm, settings.joint_margin)
        if q_neutral is None
        else torch.clamp(_checked(q_neutral, (arm.dof,), "q_neutral", f"a configuration of {arm.name}"), lo, hi)
    )
    if R_target is not None:
        R_target = _checked(R_target, (3, 3), "R_target", "a rotation matrix, base frame")
    task = _Task(arm, x_target, R_target, settings.orientation_weight)
    M = arm.mass_matrix(q_prev[None])[0]
    W_pick = M + settings.nearness_regularization * torch.eye(arm.dof, dtype=torch.float64)
    q = _seeds(arm, q_prev, q_neutral, lo, hi, settings)
    W = W_pick
    if settings.nearness_regularization > 0:  # every seed once under M, once under M + eps I
        n = q.shape[0]
        q = torch.cat([q, q])
        W = torch.cat([M.expand(n, -1, -1), W_pick.expand(n, -1, -1)])
    S, d = q.shape
    eye = torch.eye(d, dtype=torch.float64)
    r, A, _, _ = task(q)
    mu = torch.full((S,), settings.damping, dtype=torch.float64)
    lam = settings.nearness_weight

    def cost(q, r, lam):
        return (r * r).sum(-1) + lam * _quadratic(q - q_prev, W)

    iterations = 0
    while iterations < settings.max_iterations:
        iterations += 1
        c = cost(q, r, lam)  # lambda changed
        dprev = q - q_prev
        H = A.transpose(1, 2) @ A + lam * W + mu[:, None, None] * eye
        g = (A.transpose(1, 2) @ r[..., None])[..., 0] - lam * _times(dprev, W)
        step = torch.linalg.solve(H, g)
        blocked = ((q <= lo + 1e-12) & (step < 0)) | ((q >= hi - 1e-12) & (step > 0))
        if bool(blocked.any()):
            free = (~blocked).to(q.dtype)
            Hf = free[:, :, None] * H * free[:, None, :] + torch.diag_embed(1.0 - free)
            step = torch.linalg.solve(Hf, g * free)
        q_new = torch.clamp(q + step, lo, hi)
        r_new, A_new, _, _ = task(q_new)
        c_new = cost(q_new, r_new, lam)
        better = c_new < c
        q = torch.where(better[:, None], q_new, q)
        r = torch.where(better[:, None], r_new, r)
        A = torch.where(better[:, None, None], A_new, A)
        mu = torch.where(better, (mu / 3).clamp(min=1e-9), (mu * 10).clamp(max=1e6))
        small_step = (step.abs().max(-1).values < 1e-10) | (mu >= 1e6)
        converged = (r.norm(dim=-1) < settings.tolerance) | small_step
        done = converged & (lam < settings.nearness_floor)
        if bool(done.all()):
            break
        lam *= settings.nearness_decay
        if lam < settings.nearness_floor * 1e-3:
            lam = 0.0
    _, _, e, w = task(q)
    res_pos = e.norm(dim=-1)
    res_rot = w.norm(dim=-1) if w is not None else torch.full_like(res_pos, torch.nan)
    res = r.norm(dim=-1)
    dprev = q - q_prev
    dist = _quadratic(dprev, W_pick).clamp(min=0).sqrt()
    near_best = res <= res.min() + settings.equal_residual
    pick = int(torch.argmin(torch.where(near_best, dist, torch.full_like(dist, torch.inf))))
    return IKSolution(
        q=q[pick].clone(),
        residual_m=float(res_pos[pick]),
        orientation_error_rad=float(res_rot[pick]),
        distance_to_previous=float(dist[pick]),
        reachable=bool(res_pos[pick] <= settings.reach_tolerance)
        and (R_target is None or bool(res_rot[pick] <= settings.orientation_tolerance)),
        iterations=iterations,
    )


def _quadratic(dq: torch.Tensor, W: torch.Tensor) -> torch.Tensor:
    """dq_s^T W_s dq_s (S,) for dq (S, d) and W (d, d) or one per row (S, d, d)."""
    if W.dim() == 2:
        return torch.einsum("si,ij,sj->s", dq, W, dq)
    return torch.einsum("si,sij,sj->s", dq, W, dq)


def _times(dq: torch.Tensor, W: torch.Tensor) -> torch.Tensor:
    """dq_s^T W_s (S, d) for dq (S, d) and W (d, d) or one per row (S, d, d)."""
    return dq @ W if W.dim() == 2 else torch.einsum("si,sij->sj", dq, W)


def _checked(value, shape: tuple[int, ...], name: str, what: str) -> torch.Tensor:
    """``value`` as a float64 tensor of ``shape`` with finite entries, else RetargetingError."""
    tensor = torch.as_tensor(value, dtype=torch.float64)
    if tensor.numel() != torch.Size(shape).numel():
        raise RetargetingError(f"{name} has shape {tuple(tensor.shape)}; expected {shape} ({what}).")
    tensor = tensor.reshape(shape)
    if not bool(torch.isfinite(tensor).all()):
        raise RetargetingError(f"{name} contains NaN or inf; give finite values ({what}).")
    return tensor


def solve_key_configurations(
    arm,
    key_poses,
    *,
    orientation: bool = False,
    q_neutral: torch.Tensor | None = None,
    settings: IKSettings | None = None,
) -> RobotKeyConfigurations:
    """IK for every key pose in order, each warm-started from the previous solution (the first
    from ``q_neutral``). Out-of-reach poses warn (:class:`ReachabilityWarning`)."""
    settings = settings or IKSettings()
    if key_poses.robot_arm != arm.name:
        raise RetargetingError(
            f"the key poses were mapped for {key_poses.robot_arm} but the IK arm is {arm.name}; "
            "map and solve with the same robot arm."
        )
    q_neutral = (
        neutral_configuration(arm, settings.joint_margin)
        if q_neutral is None
        else _checked(q_neutral, (arm.dof,), "q_neutral", f"a configuration of {arm.name}")
    )
    q_prev = q_neutral
    qs, res, rot, ok = [], [], [], []
    for g, frame in enumerate(key_poses.frames):
        R = key_poses.orientations_robot[g] if orientation else None
        sol = solve_ik(arm, key_poses.positions_robot[g], q_prev, R_target=R, q_neutral=q_neutral, settings=settings)
        if not sol.reachable:
            turned = "" if R is None else f" and {math.degrees(sol.orientation_error_rad):.0f} deg"
            warnings.warn(
                f"key pose {g} (frame {frame}, t = {float(key_poses.times[g]):.2f} s) is out of "
                f"reach of {arm.name}: the nearest reachable hand pose is "
                f"{1e3 * sol.residual_m:.0f} mm{turned} from the target; using it.",
                ReachabilityWarning,
                stacklevel=2,
            )
        qs.append(sol.q)
        res.append(sol.residual_m)
        rot.append(sol.orientation_error_rad)
        ok.append(sol.reachable)
        q_prev = sol.q
    return RobotKeyConfigurations(
        q=torch.stack(qs),
        residuals_m=torch.tensor(res, dtype=torch.float64),
        orientation_errors_rad=torch.tensor(rot, dtype=torch.float64),
        reachable=torch.tensor(ok, dtype=torch.bool),
        times=key_poses.times.clone(),
        frames=tuple(key_poses.frames),
        joint_names=tuple(arm.joint_names),
        robot_arm=arm.name,
        joint_margin=settings.joint_margin,
    )
