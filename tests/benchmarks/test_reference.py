"""The plain reference solver of the speed benchmark: it solves the project's problem (the
same metric to rounding), its B-spline is a partition of unity with exact derivatives, and
it reduces the energy of the straight line."""

import torch

from geodesic_transfer.benchmarks import geodesic as geodesic_bench
from geodesic_transfer.benchmarks.reference import ReferenceArm, bspline_basis, solve_reference
from geodesic_transfer.benchmarks.speed import SPHERE_RADIUS
from geodesic_transfer.robot import load_robot


def test_reference_metric_equals_the_project_metric():
    arm = load_robot("armar6", "right")
    q0, q1, centers = geodesic_bench.problems(arm, 4, seed=1)
    q = torch.cat([q0, q1, 0.5 * (q0 + q1)])
    G_ref = ReferenceArm(arm).metric(q, centers[0], SPHERE_RADIUS)
    G_project = geodesic_bench.metric_for(arm, centers[0])(q)
    assert torch.allclose(G_ref, G_project, rtol=1e-10, atol=1e-10 * float(G_project.abs().max()))


def test_bspline_basis_is_a_partition_of_unity_with_its_derivative():
    t = torch.linspace(0.01, 0.99, 41, dtype=torch.float64)
    A0, A1 = bspline_basis(8, t)
    assert A0.shape == (41, 10) and torch.allclose(A0.sum(1), torch.ones(41, dtype=torch.float64))
    assert bool((A0 >= 0).all())
    h = 1e-6
    numeric = (bspline_basis(8, t + h)[0] - bspline_basis(8, t - h)[0]) / (2 * h)
    assert torch.allclose(A1, numeric, atol=1e-6)


def test_reference_solve_lowers_the_straight_line_energy():
    arm = load_robot("armar6", "right")
    ref = ReferenceArm(arm)
    q0, q1 = arm.lower + 0.3 * (arm.upper - arm.lower), arm.lower + 0.6 * (arm.upper - arm.lower)
    far = torch.tensor([5.0, 5.0, 5.0], dtype=torch.float64)  # the sphere cannot matter
    _, energy_line = solve_reference(ref, q0, q1, far, SPHERE_RADIUS, K=4, N=16, max_iter=1)
    c, energy = solve_reference(ref, q0, q1, far, SPHERE_RADIUS, K=4, N=16, max_iter=40)
    assert c.shape == (4, arm.dof) and energy < energy_line
