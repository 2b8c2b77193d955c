"""FK, M(q) and Coriolis terms against pinocchio on the same sanitised URDF."""

import numpy as np
import torch

from geodesic_transfer.metrics.kinetic import KineticEnergyMetric
from tests.robot import pinocchio_oracle as oracle
from tests.robot.conftest import random_configurations


def test_mass_matrix_and_fk_match_pinocchio(arm):
    model = oracle.reduced_model(arm)
    data = model.createData()
    q = random_configurations(arm, 100, seed=1)
    M = arm.mass_matrix(q)
    poses = arm.forward_kinematics(q)
    rel_errors, fk_errors = [], []
    for i in range(len(q)):
        q_pin = oracle.to_pinocchio(model, arm, q[i].numpy())
        M_ref = oracle.mass_matrix(model, data, q_pin)
        rel_errors.append(np.linalg.norm(M[i].numpy() - M_ref) / np.linalg.norm(M_ref))
        ref = oracle.link_poses(model, data, q_pin, arm.base_link, arm.link_names)
        fk_errors += [np.abs(poses[n][i].numpy() - ref[n]).max() for n in arm.link_names]
    assert max(rel_errors) < 1e-9
    assert max(fk_errors) < 1e-12


def test_coriolis_from_christoffel_matches_rnea(arm):
    model = oracle.reduced_model(arm)
    data = model.createData()
    metric = KineticEnergyMetric(arm)
    q = random_configurations(arm, 20, seed=2)
    qd = torch.randn(20, arm.dof, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    gamma = metric.christoffel(q)
    coriolis = torch.einsum("bij,bjkl,bk,bl->bi", metric(q), gamma, qd, qd)
    for i in range(len(q)):
        q_pin = oracle.to_pinocchio(model, arm, q[i].numpy())
        ref = oracle.coriolis(model, data, q_pin, qd[i].numpy())
        assert np.abs(coriolis[i].numpy() - ref).max() < 1e-8
