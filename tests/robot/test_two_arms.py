"""The two-arm model of ARMAR-6: 16 joints, block-diagonal M(q), kinematics of both arms."""

import numpy as np
import pytest
import torch

from geodesic_transfer.errors import RobotModelError
from geodesic_transfer.robot import load_robot
from geodesic_transfer.robot.two_arms import TwoArmModel, load_two_arms
from tests.robot.conftest import random_configurations


@pytest.fixture(scope="module")
def model():
    return load_two_arms("armar6")


def test_joints_limits_and_parts(model):
    right, left = model.arms
    assert model.dof == 16 and model.split == 8
    assert model.joint_names == right.joint_names + left.joint_names
    assert torch.equal(model.lower, torch.cat([right.lower, left.lower]))
    assert torch.equal(model.upper, torch.cat([right.upper, left.upper]))
    assert "torso_joint" in model.frozen_values
    assert not set(model.frozen_values) & set(model.joint_names)
    q = random_configurations(model, 3, seed=4)
    a, b = model.parts(q)
    assert torch.equal(model.join(a, b), q)
    assert model.arm_of_link("hand_fixed_r1") == "right" and model.arm_of_link("hand_fixed_r0") == "left"
    assert model.arm_of_link("torso") is None


def test_link_poses_and_jacobians_are_the_arms(model):
    right, left = model.arms
    q = random_configurations(model, 5, seed=5)
    qr, ql = model.parts(q)
    T = model.link_transforms(q)
    for arm, part in ((right, qr), (left, ql)):
        T_arm = arm.link_transforms(part)
        for name in arm.moving_links():
            i = model.link_index(name)
            assert torch.allclose(T[:, i], T_arm[:, i], atol=1e-14, rtol=0)
    for name in ("torso", "head_base"):
        if name in model.link_names:
            i = model.link_index(name)
            assert torch.allclose(T[:, i], right.link_transforms(qr)[:, i], atol=1e-14, rtol=0)
    J = model.jacobian(q, "hand_fixed_r0")
    assert torch.allclose(J[:, :, 8:], left.jacobian(ql, "hand_fixed_r0"), atol=1e-14, rtol=0)
    assert torch.all(J[:, :, :8] == 0)
    J = model.jacobian(q, "hand_fixed_r1")
    assert torch.allclose(J[:, :, :8], right.jacobian(qr, "hand_fixed_r1"), atol=1e-14, rtol=0)
    assert torch.all(J[:, :, 8:] == 0)
    # the point Jacobian against finite differences of the point position
    links, pts = ["arm_t67_r0", "arm_t56_r1", "torso"], torch.tensor([[0.01, 0.02, 0.03]] * 3, dtype=torch.float64)
    x, Jp = model.point_jacobians(q[:1], links, pts)
    eps = 1e-6
    for k in range(model.dof):
        dq = torch.zeros(1, model.dof, dtype=torch.float64)
        dq[0, k] = eps
        fd = (model.point_positions(q[:1] + dq, links, pts) - model.point_positions(q[:1] - dq, links, pts)) / (2 * eps)
        assert torch.allclose(Jp[0, :, :, k], fd[0], atol=1e-8)


def test_mass_matrix_is_block_diagonal(model):
    q = random_configurations(model, 4, seed=6)
    M = model.mass_matrix(q)
    qr, ql = model.parts(q)
    assert torch.allclose(M[:, :8, :8], model.arms[0].mass_matrix(qr), atol=0, rtol=0)
    assert torch.allclose(M[:, 8:, 8:], model.arms[1].mass_matrix(ql), atol=0, rtol=0)
    assert torch.all(M[:, :8, 8:] == 0) and torch.all(M[:, 8:, :8] == 0)
    assert model.mass_matrix(q[0]).shape == (16, 16)


def test_mass_matrix_and_fk_match_pinocchio_on_the_combined_model(model):
    pytest.importorskip("pinocchio")
    from tests.robot import pinocchio_oracle as oracle

    pin_model = oracle.reduced_model(model)  # torso and head locked, both arms free
    assert pin_model.nv == 16
    data = pin_model.createData()
    q = random_configurations(model, 50, seed=7)
    M = model.mass_matrix(q)
    poses = model.forward_kinematics(q)
    rel, fk = [], []
    for i in range(len(q)):
        q_pin = oracle.to_pinocchio(pin_model, model, q[i].numpy())
        # pinocchio orders the velocity coordinates by its joint tree: map them to ours
        order = [pin_model.joints[pin_model.getJointId(n)].idx_v for n in model.joint_names]
        M_ref = oracle.mass_matrix(pin_model, data, q_pin)[np.ix_(order, order)]
        rel.append(np.linalg.norm(M[i].numpy() - M_ref) / np.linalg.norm(M_ref))
        ref = oracle.link_poses(pin_model, data, q_pin, model.base_link, model.link_names)
        fk += [np.abs(poses[n][i].numpy() - ref[n]).max() for n in model.link_names]
    assert max(rel) < 1e-9
    assert max(fk) < 1e-12


def test_bad_combinations_are_refused():
    right = load_robot("armar6", "right")
    with pytest.raises(RobotModelError, match="share the joints"):
        TwoArmModel(right, right)
    with pytest.raises(RobotModelError, match="different torso|hold the joint"):
        TwoArmModel(right, load_robot("armar6", "left", torso_height=-0.1))
    with pytest.raises(RobotModelError, match="two arms"):
        load_two_arms("armar6").arm_length()
    with pytest.raises(RobotModelError, match="no right and left arm"):
        load_two_arms("panda")
    with pytest.raises(RobotModelError, match="neither arm"):
        load_two_arms("armar6", limits={"nope": (0.0, 1.0)})
