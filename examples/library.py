"""A collision-free geodesic of ARMAR-6's right arm around a table given in the world frame."""

import torch

from geodesic_transfer import (
    BoxObstacle,
    JointLimitMetric,
    KineticEnergyMetric,
    ObstacleProvider,
    TaskSpaceRegionMetric,
    load_robot,
    make_barrier,
    solve_geodesic,
)

arm = load_robot("armar6", "right")  # kinematics in the arm's base frame ("torso")
table = BoxObstacle(center=[0.7, -0.1, 0.8], size=[0.3, 0.8, 0.04])  # world frame (m), z up
M = KineticEnergyMetric(arm)
joints, regions = make_barrier("compact", sigma=0.1, d0=0.2), make_barrier("compact", sigma=0.1, d0=0.05)
G = (  # the default strict variant: compact inverse barriers relative to M, exactly M beyond d0
    M
    + JointLimitMetric(arm.lower, arm.upper, joints, floor=1e-3, relative_to=M)
    + TaskSpaceRegionMetric(arm, ObstacleProvider(arm, obstacles=[table]), regions, floor=1e-3, relative_to=M)
)
q_start = torch.tensor([0.642, 0.286, -0.085, 0.157, 0.095, -0.617, 0.542, -1.295], dtype=torch.float64)
q_goal = torch.tensor([1.296, 1.529, -0.14, -0.353, 1.873, -0.12, 0.333, 0.836], dtype=torch.float64)
m_path = solve_geodesic(M, q_start, q_goal).spline.control_points  # start from M's geodesic (B, K, d)
solution = solve_geodesic(G, q_start, q_goal, initial_control_points=m_path)

t = torch.linspace(0.0, 1.0, 321, dtype=torch.float64)
q, qd = solution.spline.positions(t), solution.spline.velocities(t)  # (1, 321, 8) each
weights = torch.full((len(t),), 1.0 / len(t), dtype=torch.float64)
hand = arm.to_world(arm.link_pose(q[0], "hand_fixed_r1")[:, :3, 3])  # (321, 3), world frame
outside = ((hand - torch.tensor(table.center)).abs() - torch.tensor(table.size) / 2).clamp(min=0)
print(f"certified: {bool(solution.success[0])}")
print(f"length under M: {float(M.curve_length(q, qd, weights)[0]):.4f}")
print(f"min clearance arm-table (m): {float(solution.min_clearance['obstacle'][0]):.4f}")
print(f"min clearance hand-table, world frame (m): {float(outside.norm(dim=-1).min()):.4f}")
print(f"hand start -> goal, world frame (m): {hand[0].numpy().round(3)} -> {hand[-1].numpy().round(3)}")
