"""Scores of a trajectory against hand-computed values."""

import math

import pytest
import torch

from geodesic_transfer.evaluation.scores import SCORE_KEYS, score_trajectory
from geodesic_transfer.metrics.task_space import PointSphereProvider
from geodesic_transfer.robot.planar import planar_arm


def test_scores_of_a_known_trajectory():
    arm = planar_arm(limit=1.0)
    times = torch.linspace(0.0, 1.0, 101, dtype=torch.float64)
    q = torch.stack([1.2 * torch.sin(torch.pi * times), torch.zeros_like(times)], -1)  # joint 1 passes its limit
    qd = torch.gradient(q, spacing=(times,), dim=0)[0]
    obstacle = PointSphereProvider(arm, ["tip"], [[0.0, 0.0, 0.0]], [0.1], [[2.0, 0.0, 0.0]], [0.2])
    scores, series = score_trajectory(
        arm,
        times,
        q,
        qd,
        obstacle_provider=obstacle,
        keypose_indices=[0, 100],
        keypose_targets=torch.tensor([[2.0, 0, 0], [2.0, 0, 0]], dtype=torch.float64),
    )
    assert set(scores) == set(SCORE_KEYS)
    beyond = (q[:, 0].abs() > 1.0).double().mean() * 100
    assert scores["joint_limit_violation_pct"] == pytest.approx(float(beyond), abs=0.01)
    # the tip starts and ends at (2, 0): inside the 0.3 m clearance of the obstacle sphere
    assert scores["obstacle_collision_pct"] > 0 and scores["min_distance_m"] == pytest.approx(-0.3, abs=1e-9)
    assert scores["keypose_error_m"] == pytest.approx(0.0, abs=1e-12)
    # l_M = integral of sqrt(qd^T M qd) dt; with q2 = 0 fixed, M_11 is constant along the path
    M11 = float(arm.mass_matrix(torch.zeros(1, 2, dtype=torch.float64))[0, 0, 0])
    expected = math.sqrt(M11) * float(torch.trapezoid(qd[:, 0].abs(), times))
    assert scores["length_kinetic"] == pytest.approx(expected, rel=1e-3)
    assert scores["velocity_limit_ratio"] == pytest.approx(float(qd.abs().max()) / 3.0, rel=1e-3)
    assert series["min_obstacle_distance"].shape == (101,)
