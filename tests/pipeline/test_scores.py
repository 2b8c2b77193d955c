"""Scores of a trajectory against hand-computed values."""

import math

import pytest
import torch

from geodesic_transfer.evaluation.scores import SCORE_KEYS, Trajectory, score_trajectory
from geodesic_transfer.metrics.task_space import PointSphereProvider
from geodesic_transfer.robot.planar import planar_arm
from geodesic_transfer.scene import KeyConfigurations, Scene

ARM = planar_arm(limit=1.0)
TIMES = torch.linspace(0.0, 1.0, 101, dtype=torch.float64)


def _scores(q, qd, key_indices=None, targets=None, reference=None, segment_starts=None):
    """Scores of the planar arm's path q (101, 2) over TIMES, with a 0.1 m sphere on its tip
    against a 0.2 m sphere at (2, 0, 0) (a 0.3 m clearance); key poses ``targets`` at the
    samples ``key_indices``, the human hand path ``reference`` at TIMES."""
    obstacle = PointSphereProvider(ARM, ["tip"], [[0.0, 0.0, 0.0]], [0.1], [[2.0, 0.0, 0.0]], [0.2])
    keys = None
    if targets is not None or reference is not None:
        index = list(key_indices) if key_indices is not None else [0, len(TIMES) - 1]
        keys = KeyConfigurations(
            q[index], TIMES[index], targets, 100.0, reference, TIMES if reference is not None else None
        )
    scene = Scene(ARM, keys, obstacle_provider=obstacle)
    return score_trajectory(Trajectory(TIMES, q, qd, segment_starts), scene)


def test_scores_of_a_known_trajectory():
    arm, times = ARM, TIMES
    q = torch.stack([1.2 * torch.sin(torch.pi * times), torch.zeros_like(times)], -1)  # joint 1 passes its limit
    qd = torch.gradient(q, spacing=(times,), dim=0)[0]
    targets = torch.tensor([[2.0, 0, 0], [2.0, 0, 0]], dtype=torch.float64)
    scores, series = _scores(q, qd, key_indices=[0, 100], targets=targets)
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


def test_scores_of_an_asymmetric_trajectory_are_exact():
    """q1 = 1.2 sin(pi t / 2) (slow at the end, fast at the start): the trapezoid rule of l_M,
    the exact share of samples beyond the limit and inside the obstacle clearance, a key-pose
    error at one key only (max, not mean), and the hand-path deviation as the mean distance."""
    arm, times = ARM, TIMES
    q = torch.stack([1.2 * torch.sin(0.5 * torch.pi * times), torch.zeros_like(times)], -1)
    qd = torch.stack([0.6 * torch.pi * torch.cos(0.5 * torch.pi * times), torch.zeros_like(times)], -1)
    tip = arm.link_pose(q, "tip")[:, :3, 3]
    targets = torch.stack([tip[0], tip[60] + torch.tensor([0.0, 0.03, 0.04], dtype=torch.float64)])
    reference = tip + torch.tensor([0.0, 0.0, 0.01], dtype=torch.float64)  # 1 cm above the path
    scores, _ = _scores(q, qd, key_indices=[0, 60], targets=targets, reference=reference)
    M11 = float(arm.mass_matrix(torch.zeros(1, 2, dtype=torch.float64))[0, 0, 0])
    speed = math.sqrt(M11) * qd[:, 0].abs()
    trapezoid = float((0.5 * (speed[1:] + speed[:-1]) * torch.diff(times)).sum())
    one_sided = float((speed[1:] * torch.diff(times)).sum())
    assert abs(trapezoid - one_sided) > 1e-3  # the rules differ on this path
    assert scores["length_kinetic"] == pytest.approx(trapezoid, abs=1e-4)
    beyond = 100.0 * float((q[:, 0] > 1.0).double().mean())
    assert scores["joint_limit_violation_pct"] == pytest.approx(beyond, abs=0.005)
    inside = 100.0 * float(
        ((tip - torch.tensor([2.0, 0.0, 0.0], dtype=torch.float64)).norm(dim=-1) < 0.3).double().mean()
    )
    assert 0 < inside < 100 and scores["obstacle_collision_pct"] == pytest.approx(inside, abs=0.005)
    assert scores["keypose_error_m"] == pytest.approx(0.05, abs=1e-5)
    assert scores["hand_path_deviation_m"] == pytest.approx(0.01, abs=1e-5)
    assert scores["self_collision_pct"] is None  # no self provider: nothing measured


def test_segment_start_velocities_count_in_the_velocity_ratio_and_length():
    """Two segments of q1 meeting at t = 0.5: the first at speed 1, the second at speed 4
    (a velocity jump). The boundary sample's qd row holds the first segment's end velocity;
    with SegmentStarts the second's start velocity counts in the velocity ratio, and the
    length is the sum of the two segments' own trapezoid sums."""
    from geodesic_transfer.evaluation.scores import SegmentStarts

    half = TIMES <= 0.5
    q1 = torch.where(half, TIMES, 0.5 + 4.0 * (TIMES - 0.5))
    q = torch.stack([0.2 * q1, torch.zeros_like(TIMES)], -1)
    qd = torch.stack([0.2 * torch.where(half, 1.0, 4.0), torch.zeros_like(TIMES)], -1)
    boundary = int(torch.nonzero(half).max())  # t = 0.5, qd = 0.2: the first segment's end
    starts = SegmentStarts(torch.tensor([boundary]), torch.tensor([[0.8, 0.0]], dtype=torch.float64))
    plain, _ = _scores(q, qd)
    scored, _ = _scores(q, qd, segment_starts=starts)
    assert plain["velocity_limit_ratio"] == pytest.approx(0.8 / 3.0, abs=1e-4)  # the later samples
    qd_start_only = qd.clone()
    qd_start_only[boundary + 1 :] = 0.2  # now only the start velocity exceeds 0.2
    assert _scores(q, qd_start_only)[0]["velocity_limit_ratio"] == pytest.approx(0.2 / 3.0, abs=1e-4)
    assert _scores(q, qd_start_only, segment_starts=starts)[0]["velocity_limit_ratio"] == pytest.approx(
        0.8 / 3.0, abs=1e-4
    )
    root_M11 = math.sqrt(float(ARM.mass_matrix(torch.zeros(1, 2, dtype=torch.float64))[0, 0, 0]))
    exact = root_M11 * (0.2 * 0.5 + 0.8 * 0.5)  # each segment's speed is constant
    assert scored["length_kinetic"] == pytest.approx(exact, abs=1e-4)
    # without: the interval after the boundary starts at the first segment's speed, 0.2 not 0.8
    assert plain["length_kinetic"] == pytest.approx(exact - 0.5 * (0.8 - 0.2) * 0.01 * root_M11, abs=1e-4)
