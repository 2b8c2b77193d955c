"""The active set of a compactly supported barrier: a task-space region term evaluates only
the regions nearer than the barrier's support, and gives the metric (and its gradient) of
all regions, whose other terms are exactly zero."""

import pytest
import torch

from geodesic_transfer.collision.obstacles import table
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider, share_evaluation
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.metrics import KineticEnergyMetric, TaskSpaceRegionMetric, make_barrier
from geodesic_transfer.metrics.task_space import PointSphereProvider, active_witnesses
from geodesic_transfer.robot import load_robot
from geodesic_transfer.robot.kinematics_cache import shared_kinematics

DT = torch.float64
# right hand under / at the table (tests/collision/test_providers.py): several regions near
NEAR = [
    [0.626, 0.714, -0.19, 0.513, 0.807, 0.145, 0.473, -1.52],
    [0.276, 1.116, 0.032, 0.822, 1.396, -0.162, -0.118, -1.52],
]


@pytest.fixture(scope="module")
def arm():
    return load_robot("armar6", "right")


@pytest.fixture(scope="module")
def providers(arm):
    model = load_collision_model()
    self_p, table_p = SelfCollisionProvider(arm, model), ObstacleProvider(arm, model, [table()])
    share_evaluation(self_p, table_p)
    return self_p, table_p


def _configurations(arm, n=14, seed=3):
    g = torch.Generator().manual_seed(seed)
    q = arm.lower + (arm.upper - arm.lower) * (0.1 + 0.8 * torch.rand(n, arm.dof, generator=g, dtype=DT))
    return torch.cat([torch.tensor(NEAR, dtype=DT), q])


def _all_regions(term, q):
    """The metric of every region (the path without an active set)."""
    return term.metric_from_geometry(term.region_geometry(q), q)


def test_only_the_compact_barrier_has_a_support():
    assert make_barrier("compact", sigma=0.1, d0=0.05).support == 0.05
    for kind, params in (("inv", {"sigma": 1.0}), ("exp", {"sigma": 1.0, "lam": 0.05}), ("log", {"sigma": 1.0})):
        assert make_barrier(kind, **params).support is None


def test_the_barrier_and_its_gradient_vanish_exactly_beyond_the_support():
    barrier = make_barrier("compact", sigma=0.1, d0=0.05)
    d = torch.tensor([0.05, 0.06, 1.0], dtype=DT, requires_grad=True)
    b = barrier.evaluate_clamped(d, 1e-3)
    (g,) = torch.autograd.grad(b.sum(), d)
    assert torch.equal(b, torch.zeros(3, dtype=DT)) and torch.equal(g, torch.zeros(3, dtype=DT))


def test_witnesses_of_a_region_subset_equal_those_of_all_regions(arm, providers):
    q = _configurations(arm)
    for provider in providers:
        columns = torch.tensor([0, 3, provider.num_regions - 1])
        with shared_kinematics():
            frames = arm.joint_frames(q)
            full = provider.witnesses(q, frames)
            part = provider.witnesses_of(q, frames, columns)
        for name in ("distance", "normal", "position_a", "position_b", "link_a", "link_b"):
            assert torch.equal(getattr(part, name), getattr(full.select(columns), name)), name


@pytest.mark.parametrize("relative", [False, True])
def test_active_set_metric_and_gradient_equal_all_regions(arm, providers, relative):
    kinetic = KineticEnergyMetric(arm)
    barrier = make_barrier("compact", sigma=0.1, d0=0.05)
    terms = [
        TaskSpaceRegionMetric(arm, p, barrier, floor=1e-3, relative_to=kinetic if relative else None) for p in providers
    ]
    q = _configurations(arm).requires_grad_(True)
    with shared_kinematics():
        d = torch.cat([p.signed_distances(q.detach()) for p in providers], 1)
    active = (d < 0.05).any(0)
    assert 0 < int(active.sum()) < active.numel() // 4  # a real cut, yet not empty
    v = torch.randn(q.shape, dtype=DT, generator=torch.Generator().manual_seed(0))
    fast = type(terms[0]).summed_metric_tensor(terms, q)
    slow = sum(_all_regions(t, q) for t in terms)
    scale = slow.detach().abs().max()
    assert float((fast - slow).detach().abs().max()) <= 1e-12 * float(scale)
    quad = lambda G: torch.einsum("bi,bij,bj->", v, G, v)  # noqa: E731
    (g_fast,) = torch.autograd.grad(quad(fast), q)
    (g_slow,) = torch.autograd.grad(quad(slow), q)
    assert float((g_fast - g_slow).abs().max()) <= 1e-9 * float(g_slow.abs().max())
    for t in terms:  # one term alone: the same as its full region set
        assert torch.allclose(t.metric_tensor(q), _all_regions(t, q), rtol=1e-12, atol=1e-12 * float(scale))


def test_no_active_region_gives_a_zero_term_with_a_gradient_path(arm, providers):
    barrier = make_barrier("compact", sigma=0.1, d0=1e-3)
    term = TaskSpaceRegionMetric(arm, providers[1], barrier, floor=1e-4)
    q = torch.zeros(2, arm.dof, dtype=DT, requires_grad=True)  # far from the table
    G = term.metric_tensor(q)
    assert G.shape == (2, arm.dof, arm.dof) and torch.equal(G.detach(), torch.zeros_like(G))


def test_providers_without_region_subsets_are_cut_after_evaluation(arm):
    sphere = PointSphereProvider(
        arm, [arm.end_link] * 2, torch.zeros(2, 3), [0.05, 0.05], [[0.5, -0.3, 0.2], [5.0, 5.0, 5.0]], [0.05, 0.05]
    )
    q = _configurations(arm, n=4)
    with shared_kinematics():
        result = active_witnesses(sphere, q, arm.joint_frames(q), below=1.0)
    assert result.distance.shape == (q.shape[0], 1) and result.link_a.tolist() == [arm.link_index(arm.end_link)]
