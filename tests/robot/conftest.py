import pytest
import torch

from geodesic_transfer.robot import load_robot

ARMS = [("armar6", "right"), ("armar6", "left"), ("panda", "arm"), ("g1", "right"), ("g1", "left")]


@pytest.fixture(scope="session", params=ARMS, ids=lambda p: f"{p[0]}-{p[1]}")
def arm(request):
    return load_robot(*request.param)


def random_configurations(arm, n: int, seed: int = 0, dtype=torch.float64) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    u = torch.rand(n, arm.dof, generator=g, dtype=torch.float64)
    return (arm.lower + (arm.upper - arm.lower) * u).to(dtype)
