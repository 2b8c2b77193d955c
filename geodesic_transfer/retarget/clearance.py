"""Move key configurations out of self-collision and obstacles, keeping the hand target.

IK places the hand; it knows nothing of collisions, and a barrier-metric geodesic cannot
start or end inside a region. For each key configuration closer than ``margin`` to a region
(capsule distances), minimise

    |x(q) - x*|^2 + 10 sum_r relu(2 margin - d_r(q))^2 + 10 sum_i relu(m_l - margin_i(q))^2
    + 1e-4 |q - q_ik|^2

from the IK solution (L-BFGS), margin_i the joint-limit margins and m_l ``limit_margin``;
the result is clipped 1 mm inside the limits. The hand error this costs is returned per key
pose, and a :class:`~geodesic_transfer.retarget.ik.ReachabilityWarning` names every moved
key whose hand ends more than ``tolerance`` (5 mm, the IK's reach tolerance) from its
target (measured on the real motions: up to 46 mm on wave_left01, where the arm is close
to the torso).
"""

from __future__ import annotations

import warnings

import torch

from geodesic_transfer.retarget.ik import IKSettings, ReachabilityWarning


def clear_key_configurations(
    arm,
    q: torch.Tensor,
    hand_targets: torch.Tensor,
    providers,
    margin: float = 0.01,
    limit_margin: float = 0.02,
    iterations: int = 60,
    tolerance: float = IKSettings.reach_tolerance,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Returns the cleared configurations (G+1, d) and their hand errors (G+1,) m."""
    providers = [p for p in providers if p is not None and p.num_regions]
    q = q.detach().clone()

    def clearance(qs: torch.Tensor) -> torch.Tensor:
        values = [p.signed_distances(qs).min(-1).values for p in providers]
        return torch.stack(values, 0).min(0).values if values else torch.full(qs.shape[:1], torch.inf)

    with torch.no_grad():
        bad = torch.nonzero(clearance(q) <= margin).flatten().tolist()
    for i in bad:
        q0 = q[i].clone()
        x = q0.clone().requires_grad_(True)
        optimizer = torch.optim.LBFGS([x], max_iter=iterations, line_search_fn="strong_wolfe")

        def closure(x=x, q0=q0, target=hand_targets[i], optimizer=optimizer):
            optimizer.zero_grad()
            hand = arm.link_pose(x[None])[0, :3, 3]
            cost = (hand - target).pow(2).sum() + 1e-4 * (x - q0).pow(2).sum()
            for p in providers:
                d = p.signed_distances(x[None])[0]
                cost = cost + 10.0 * torch.relu(2 * margin - d).pow(2).sum()
            limits = torch.minimum(x - arm.lower, arm.upper - x)
            cost = cost + 10.0 * torch.relu(limit_margin - limits).pow(2).sum()
            cost.backward()
            return cost

        for _ in range(3):
            optimizer.step(closure)
        with torch.no_grad():
            q[i] = torch.minimum(torch.maximum(x.detach(), arm.lower + 1e-3), arm.upper - 1e-3)
    with torch.no_grad():
        errors = torch.linalg.norm(arm.link_pose(q)[:, :3, 3] - hand_targets, dim=-1)
        still = torch.nonzero(clearance(q) <= 0).flatten().tolist()
    off = [i for i in bad if i not in still and float(errors[i]) > tolerance]
    if off:
        listed = ", ".join(f"{i}: {1e3 * float(errors[i]):.1f} mm" for i in off)
        warnings.warn(
            f"key configuration(s) moved out of collision now miss their hand target by more "
            f"than {1e3 * tolerance:.0f} mm ({listed}); keypose_error_m reports the largest.",
            ReachabilityWarning,
            stacklevel=2,
        )
    if still:
        warnings.warn(
            f"key configuration(s) {still} could not be moved out of collision; the barrier "
            "variants will refuse them (move the obstacle or change the segmentation).",
            stacklevel=2,
        )
    return q, errors
