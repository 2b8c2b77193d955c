"""Inverse dynamics tau = M qdd + C qd + g against pinocchio's rnea on the same model."""

import numpy as np
import pinocchio as pin
import pytest
import torch

from geodesic_transfer.errors import ConfigurationError
from geodesic_transfer.robot.inverse_dynamics import InverseDynamics
from tests.robot import pinocchio_oracle as oracle
from tests.robot.conftest import random_configurations


def test_inverse_dynamics_matches_rnea(arm):
    model = oracle.reduced_model(arm)
    data = model.createData()
    q = random_configurations(arm, 30, seed=4)
    g = torch.Generator().manual_seed(5)
    qd = 2.0 * torch.randn(30, arm.dof, generator=g, dtype=torch.float64)
    qdd = 5.0 * torch.randn(30, arm.dof, generator=g, dtype=torch.float64)
    tau = InverseDynamics(arm)(q, qd, qdd)
    for i in range(len(q)):
        ref = pin.rnea(model, data, oracle.to_pinocchio(model, arm, q[i].numpy()), qd[i].numpy(), qdd[i].numpy())
        assert np.abs(tau[i].numpy() - ref).max() < 1e-9 * max(1.0, np.abs(ref).max())


def test_inverse_dynamics_terms_and_batch(arm):
    """Zero motion gives gravity alone; qdd enters through M(q); a batch equals single calls."""
    dynamics = InverseDynamics(arm)
    q = random_configurations(arm, 4, seed=6)
    zero = torch.zeros_like(q)
    qdd = torch.randn(4, arm.dof, generator=torch.Generator().manual_seed(7), dtype=torch.float64)
    gravity = dynamics(q, zero, zero)
    inertial = dynamics(q, zero, qdd) - gravity
    expected = torch.einsum("bij,bj->bi", arm.mass_matrix(q), qdd)
    assert torch.allclose(inertial, expected, atol=1e-10)
    single = torch.stack([dynamics(q[i], zero[i], qdd[i]) for i in range(4)])
    assert torch.allclose(single, dynamics(q, zero, qdd), atol=1e-12)
    weightless = InverseDynamics(arm, gravity=(0.0, 0.0, 0.0))
    assert torch.allclose(weightless(q, zero, zero), torch.zeros_like(q), atol=1e-12)


def test_inverse_dynamics_refuses_bad_gravity(arm):
    with pytest.raises(ConfigurationError, match="gravity must be 3 finite numbers"):
        InverseDynamics(arm, gravity=(0.0, -9.81))
