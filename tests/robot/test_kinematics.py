"""Kinematics: derivatives, batching, dtype, Jacobians at link-fixed points."""

import pytest
import torch

from geodesic_transfer.robot import load_robot
from tests.robot.conftest import random_configurations


@pytest.fixture(scope="module")
def armar():
    return load_robot("armar6", "right")


def test_armar6_arms_have_eight_joints_and_configured_limits():
    right, left = load_robot("armar6", "right"), load_robot("armar6", "left")
    assert right.dof == left.dof == 8
    assert all(n.endswith("_r1") for n in right.joint_names)
    assert all(n.endswith("_r0") for n in left.joint_names)
    assert right.base_link == "torso" and right.end_link == "hand_fixed_r1"
    for name in ("arm_t23_joint_r1", "arm_t45_joint_r1", "arm_t67_joint_r1"):
        i = right.joint_names.index(name)
        assert right.lower[i] == pytest.approx(-torch.pi) and right.upper[i] == pytest.approx(torch.pi)
    # the right hand hangs on the -y side of the torso frame? check the sides are mirrored images
    q = torch.zeros(8, dtype=torch.float64)
    p_r = right.link_pose(q)[:3, 3]
    p_l = left.link_pose(q)[:3, 3]
    assert torch.allclose(p_r[:2], -p_l[:2], atol=1e-12) and torch.allclose(p_r[2], p_l[2])


def test_torso_height_moves_the_platform_not_the_arm():
    low = load_robot("armar6", "right", torso_height=-0.3)
    high = load_robot("armar6", "right", torso_height=0.0)
    q = torch.zeros(1, 8, dtype=torch.float64)
    dz = low.forward_kinematics(q)["platform"][0, 2, 3] - high.forward_kinematics(q)["platform"][0, 2, 3]
    assert dz == pytest.approx(0.3, abs=1e-12)
    assert torch.allclose(low.link_pose(q), high.link_pose(q), atol=1e-15)


def test_point_jacobian_matches_finite_differences(arm):
    q = random_configurations(arm, 4, seed=5)
    links = [arm.end_link, arm.moving_links()[2]]
    points = torch.tensor([[0.01, -0.02, 0.05], [0.1, 0.0, -0.03]], dtype=torch.float64)
    x, J = arm.point_jacobians(q, links, points)
    h = 1e-6
    for k in range(arm.dof):
        e = torch.zeros(arm.dof, dtype=torch.float64)
        e[k] = h
        fd = (arm.point_positions(q + e, links, points) - arm.point_positions(q - e, links, points)) / (2 * h)
        assert (fd - J[..., k]).abs().max() < 1e-8


def test_geometric_jacobian_angular_rows(armar):
    q = random_configurations(armar, 3, seed=6)
    J = armar.jacobian(q)
    h = 1e-6
    R = armar.link_pose(q)[:, :3, :3]
    for k in range(armar.dof):
        e = torch.zeros(armar.dof, dtype=torch.float64)
        e[k] = h
        dR = (armar.link_pose(q + e)[:, :3, :3] - armar.link_pose(q - e)[:, :3, :3]) / (2 * h)
        W = dR @ R.transpose(-1, -2)  # skew(omega)
        omega = torch.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], -1)
        assert (omega - J[:, 3:, k]).abs().max() < 1e-8


def test_gradgradcheck_through_forward_kinematics(armar):
    q = random_configurations(armar, 2, seed=7).requires_grad_(True)
    point = torch.tensor([[0.02, 0.01, 0.1]], dtype=torch.float64)

    def hand(q):
        return armar.point_positions(q, [armar.end_link], point)

    assert torch.autograd.gradcheck(hand, (q,))
    assert torch.autograd.gradgradcheck(hand, (q,))

    def mass(q):
        return armar.mass_matrix(q)

    assert torch.autograd.gradgradcheck(mass, (q,))


def test_hessian_of_fk_is_not_zero(armar):
    """pytorch-kinematics' default backward returns zero Hessians; ours must not."""
    q = random_configurations(armar, 1, seed=8)[0]
    H = torch.autograd.functional.hessian(lambda q: armar.link_pose(q)[0, 3], q)
    assert H.abs().max() > 1e-2


def test_batch_equals_loop_and_dtype_is_preserved(arm):
    q = random_configurations(arm, 6, seed=9)
    M = arm.mass_matrix(q)
    T = arm.link_transforms(q)
    for i in range(len(q)):
        assert torch.allclose(arm.mass_matrix(q[i]), M[i], atol=1e-14, rtol=0)
        assert torch.allclose(arm.link_pose(q[i]), T[i, arm.link_index(arm.end_link)], atol=1e-14)
    q32 = q.float()
    assert arm.mass_matrix(q32).dtype == torch.float32
    assert arm.forward_kinematics(q32)[arm.end_link].dtype == torch.float32
    assert arm.mass_matrix(q32).device == q32.device
    assert torch.allclose(arm.mass_matrix(q32).double(), M, rtol=1e-4, atol=1e-5)


def test_mass_matrix_is_symmetric_positive_definite(arm):
    M = arm.mass_matrix(random_configurations(arm, 50, seed=10))
    assert torch.allclose(M, M.transpose(-1, -2), atol=0)
    assert torch.linalg.eigvalsh(M).min() > 0


def test_nested_shared_kinematics_blocks_keep_the_outer_memo(armar, monkeypatch):
    """A summed metric shares one FK pass among its terms even when a term opens its own
    block (TaskSpaceRegionMetric.region_geometry does): the inner exit must not drop it."""
    from geodesic_transfer.robot.kinematics_cache import shared_kinematics

    calls = []
    original = type(armar)._constants

    def counting(self, dtype, device):
        calls.append(1)
        return original(self, dtype, device)

    q = random_configurations(armar, 4)
    with shared_kinematics():
        first = armar.joint_frames(q)
        with shared_kinematics():
            assert armar.joint_frames(q) is first
        monkeypatch.setattr(type(armar), "_constants", counting)
        assert armar.joint_frames(q) is first  # memo kept after the inner block
    assert calls == []
    assert armar._frames_cache is None  # dropped on leaving the outer block
