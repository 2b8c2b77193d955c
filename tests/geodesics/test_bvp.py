"""Boundary-value geodesics: strict avoidance, Fig. 5a agreement, energy, batching, errors."""

import pytest
import torch

from geodesic_transfer.errors import SolverError
from geodesic_transfer.geodesics.bvp import SolverSettings, solve_geodesic
from geodesic_transfer.geodesics.ivp import integrate_adaptive, integrate_rk4
from geodesic_transfer.metrics import JointLimitMetric, KineticEnergyMetric, make_barrier
from geodesic_transfer.metrics.regions import ConfigurationSpaceBall
from geodesic_transfer.robot.planar import planar_arm


@pytest.fixture(scope="module")
def planar():
    return planar_arm()


def _disc_problems(n: int, seed: int):
    """Start/goal pairs with a disc centred on the straight line between them (Fig. 5b)."""
    g = torch.Generator().manual_seed(seed)
    q_start = (2 * torch.rand(n, 2, generator=g, dtype=torch.float64) - 1) * 2.0
    q_goal = (2 * torch.rand(n, 2, generator=g, dtype=torch.float64) - 1) * 2.0
    t = 0.4 + 0.2 * torch.rand(n, 1, generator=g, dtype=torch.float64)
    centers = q_start + t * (q_goal - q_start)
    radii = 0.5 * torch.linalg.norm(q_goal - q_start, dim=-1) * torch.minimum(t, 1 - t)[:, 0]
    return q_start, q_goal, centers, radii


def _crosses(positions, center, radius):
    return bool((torch.linalg.norm(positions - center, dim=-1) - radius <= 0).any())


@pytest.mark.slow
def test_inverse_barrier_geodesics_strictly_avoid_a_disc(planar):
    n = 100
    q_start, q_goal, centers, radii = _disc_problems(n, seed=0)
    M = KineticEnergyMetric(planar)
    settings = SolverSettings(num_control_points=6, num_samples=32)
    dense = torch.linspace(0, 1, 10 * 32 + 1, dtype=torch.float64)
    m_only = solve_geodesic(M, q_start, q_goal, settings)
    m_crossings = sum(_crosses(m_only.positions(dense)[i], centers[i], radii[i]) for i in range(n))
    inv_violations = exp_violations = 0
    for i in range(n):
        floor = 1e-3 * float(radii[i])
        for kind, params in (("inv", dict(sigma=0.1)), ("exp", dict(sigma=1.0, lam=float(radii[i])))):
            ball = ConfigurationSpaceBall(centers[i], radii[i : i + 1], make_barrier(kind, **params), floor=floor)
            sol = solve_geodesic(M + ball, q_start[i], q_goal[i], settings)
            crossed = _crosses(sol.positions(dense)[0], centers[i], radii[i])
            if kind == "inv":
                inv_violations += crossed
                assert bool(sol.success[0]), sol.reasons[0]
                assert sol.certified[0] == (not crossed)
            else:
                exp_violations += crossed
                assert bool(sol.certified[0]) == (not crossed)  # never certified when crossing
    print(
        f"\nM-only crossings {m_crossings}/{n}, inv violations {inv_violations}/{n}, "
        f"exp violations {exp_violations}/{n}"
    )
    assert inv_violations == 0
    assert m_crossings > n // 2


def test_spline_geodesic_agrees_with_shooting(planar):
    """Fig. 5a: without regions the spline and the ODE geodesic with its initial velocity agree.

    Shooting amplifies the error of the spline's initial velocity; measured max deviations
    (rad) for (K, N) = (4, 32): 0.15, (8, 64): 0.033, (12, 128): 0.0082, (16, 256): 0.0032.
    """
    M = KineticEnergyMetric(planar)
    q_start = torch.tensor([[0.3, -1.2], [-1.0, 0.5]], dtype=torch.float64)
    q_goal = torch.tensor([[1.4, 0.9], [0.8, 1.9]], dtype=torch.float64)
    settings = SolverSettings(
        num_control_points=12, num_samples=128, energy_tolerance=1e-13, gradient_tolerance=1e-11, max_iterations=1000
    )
    sol = solve_geodesic(M, q_start, q_goal, settings)
    assert bool(sol.converged.all())
    qd0 = sol.spline.velocities(torch.tensor([0.0], dtype=torch.float64))[:, 0]
    shot = integrate_rk4(M, q_start, qd0, duration=1.0, steps=200)
    spline_q = sol.positions(shot.times)
    deviation = (shot.positions - spline_q).abs().max()
    print(f"\nmax joint-space deviation spline vs RK4 shooting: {float(deviation):.2e} rad")
    assert deviation < 1.5e-2
    adaptive = integrate_adaptive(M, q_start, qd0, duration=1.0)
    assert (adaptive.positions[:, -1] - shot.positions[:, -1]).abs().max() < 1e-6
    # geodesics have constant metric speed
    speed = M.norm(shot.positions.reshape(-1, 2), shot.velocities.reshape(-1, 2)).reshape(2, -1)
    assert ((speed.max(-1).values - speed.min(-1).values) / speed.mean(-1)).max() < 1e-6


def test_energy_end_points_and_batch_equals_loop(planar):
    M = KineticEnergyMetric(planar)
    limits = JointLimitMetric(planar.lower, planar.upper, make_barrier("inv", sigma=0.05), floor=1e-3)
    q_start = torch.tensor([[0.2, 0.3], [-2.5, 1.0], [1.0, -2.9]], dtype=torch.float64)
    q_goal = torch.tensor([[2.9, -0.4], [2.5, -1.0], [-1.0, 2.9]], dtype=torch.float64)
    settings = SolverSettings()
    batch = solve_geodesic(M + limits, q_start, q_goal, settings)
    assert bool((batch.energy <= batch.initial_energy).all())
    ends = batch.positions(torch.tensor([0.0, 1.0], dtype=torch.float64))
    assert torch.equal(ends[:, 0], q_start) and torch.equal(ends[:, 1], q_goal)
    for i in range(3):
        single = solve_geodesic(M + limits, q_start[i], q_goal[i], settings)
        assert torch.allclose(single.spline.control_points[0], batch.spline.control_points[i], atol=1e-9)
        assert single.iterations[0] == batch.iterations[i]
    assert bool(batch.success.all())


def test_several_starts_keep_the_best_local_minimum(planar):
    """A disc on the straight line between the end points: bent one way or the other, the
    solve goes round it on different sides, into minima of different energy. With starts=2
    both bends are solved as one batch (the same energies as each alone) and the lower one
    is kept."""
    from dataclasses import replace

    from geodesic_transfer.geodesics.bvp import start_factors

    assert start_factors(7) == [1.0, -1.0, 2.0, -2.0, 0.5, -0.5, 4.0]
    q_start = torch.tensor([-1.0, -0.5], dtype=torch.float64)
    q_goal = torch.tensor([1.0, 0.7], dtype=torch.float64)
    disc = ConfigurationSpaceBall((q_start + q_goal) / 2, [0.4], make_barrier("inv", sigma=0.1), floor=1e-3)
    G = KineticEnergyMetric(planar) + disc
    settings = SolverSettings()
    alone = [solve_geodesic(G, q_start, q_goal, replace(settings, initial_perturbation=p)) for p in (1e-3, -1e-3)]
    energies = [float(s.energy[0]) for s in alone]
    middle = [s.positions(torch.tensor([0.5], dtype=torch.float64))[0, 0] for s in alone]
    assert abs(energies[0] - energies[1]) > 0.3  # two different minima ...
    assert float(torch.linalg.norm(middle[0] - middle[1])) > 1.0  # ... on opposite sides
    best = solve_geodesic(G, q_start, q_goal, replace(settings, starts=2))
    assert torch.allclose(best.start_energies[0], torch.tensor(energies, dtype=torch.float64), rtol=1e-9)
    assert float(best.energy[0]) == pytest.approx(min(energies), rel=1e-9)
    assert bool(best.success[0]) and "start 2 of 2" in best.reasons[0]
    chosen = alone[int(torch.tensor(energies).argmin())]
    assert torch.allclose(best.spline.control_points, chosen.spline.control_points, atol=1e-9)
    with pytest.raises(SolverError, match="initial_perturbation != 0"):
        SolverSettings(starts=2, initial_perturbation=0.0)
    with pytest.raises(SolverError, match="builds its own initial guesses"):
        solve_geodesic(
            G, q_start, q_goal, replace(settings, starts=2), initial_control_points=chosen.spline.control_points
        )


def test_joint_limit_barrier_keeps_a_limit_crossing_path_inside(planar):
    """Joints limited to [-1, 1]: the M-geodesic between these end points overshoots joint 2's
    upper limit; the joint-limit barrier path stays inside."""
    narrow = planar_arm(limit=1.0)
    M = KineticEnergyMetric(narrow)
    q_start = torch.tensor([[-0.95, 0.9]], dtype=torch.float64)
    q_goal = torch.tensor([[0.95, 0.9]], dtype=torch.float64)
    dense = torch.linspace(0, 1, 321, dtype=torch.float64)
    m_only = solve_geodesic(M, q_start, q_goal)
    overshoot = float(m_only.positions(dense)[0, :, 1].max())
    G = M + JointLimitMetric(narrow.lower, narrow.upper, make_barrier("inv", sigma=0.05), floor=1e-3)
    sol = solve_geodesic(G, q_start, q_goal)
    inside = sol.positions(dense)[0]
    print(f"\nM-only max q2 {overshoot:.3f} (limit 1.0); barrier max q2 {float(inside[:, 1].max()):.3f}")
    assert overshoot > 1.0
    assert bool(sol.success[0]) and float(inside.abs().max()) < 1.0


def test_bad_input_and_non_convergence(planar):
    M = KineticEnergyMetric(planar)
    G = M + JointLimitMetric(planar.lower, planar.upper, make_barrier("inv", sigma=0.1))
    ok = torch.tensor([0.0, 0.0], dtype=torch.float64)
    with pytest.raises(
        SolverError, match=r"start configuration of problem\(s\) \[0\] is inside a 'joint_limits' region"
    ):
        solve_geodesic(G, torch.tensor([3.5, 0.0], dtype=torch.float64), ok)
    ball = ConfigurationSpaceBall(torch.tensor([1.0, 1.0]), torch.tensor([0.5]), make_barrier("inv", sigma=0.1))
    with pytest.raises(SolverError, match="goal configuration .* inside a 'configuration' region"):
        solve_geodesic(M + ball, ok, torch.tensor([1.1, 0.9], dtype=torch.float64))
    with pytest.raises(SolverError, match="contains NaN"):
        solve_geodesic(M, ok, torch.tensor([float("nan"), 0.0], dtype=torch.float64))
    with pytest.raises(SolverError, match=r"expected \(B, 2\)"):
        solve_geodesic(M, torch.zeros(3, dtype=torch.float64), torch.zeros(3, dtype=torch.float64))

    class NaNMetric(type(M)):
        def metric_tensor(self, q):
            G = super().metric_tensor(q)
            return torch.where(q[:, :1, None] > 0.5, torch.full_like(G, float("nan")), G)

    with pytest.raises(SolverError, match="NaN energy or gradient at iteration|non-finite energy"):
        solve_geodesic(NaNMetric(planar), ok, torch.tensor([1.0, 0.0], dtype=torch.float64))
    few = solve_geodesic(M, ok, torch.tensor([2.0, -1.0], dtype=torch.float64), SolverSettings(max_iterations=2))
    assert not bool(few.converged[0]) and not bool(few.success[0])
    assert few.reasons[0].startswith("not converged after 2 iterations")
    with pytest.raises(SolverError, match="dense_factor=5: certification needs an even factor of at least 10"):
        SolverSettings(dense_factor=5)
    with pytest.raises(SolverError, match=r"dense_factor=11: .*guard.s 2 N \+ 1 samples"):
        SolverSettings(dense_factor=11)


def test_stall_rule_stops_at_a_kink_with_a_small_loss():
    """On an energy whose minimum lies on a crease L-BFGS backtracks ever more; the stall
    rule stops it after two short steps (<= 1/64) in a row that each gained less than
    stall_tolerance x E, with fewer evaluations and an energy within 10 x stall_tolerance
    of the run without the rule (3.5e-4 here)."""
    from geodesic_transfer.geodesics.lbfgs import minimise

    scale = torch.logspace(0, 2, 12, dtype=torch.float64)
    evaluations = {}

    def make(key):
        evaluations[key] = 0

        def energy(x, idx):
            evaluations[key] += 1
            f = 0.5 * (scale * x * x).sum(-1) + 5.0 * (x[:, 0] - 0.3).abs() + 1.0  # minimum on the crease
            g = scale * x
            g[:, 0] += 5.0 * torch.sign(x[:, 0] - 0.3)
            return f, lambda: g, None

        return energy

    x0 = torch.linspace(-1.0, 1.3, 12, dtype=torch.float64)[None]
    strict = minimise(make("off"), x0, SolverSettings(stall_tolerance=0.0, restarts=0), None, 0)
    stalled = minimise(make("on"), x0, SolverSettings(restarts=0), None, 0)
    assert strict.reasons[0] == "converged"
    assert stalled.reasons[0] == "converged (stalled: tiny gains from short steps)"
    assert evaluations["on"] < evaluations["off"]
    loss = (float(stalled.f[0]) - float(strict.f[0])) / float(strict.f[0])
    assert 0.0 <= loss <= 10 * SolverSettings().stall_tolerance
    # with a restart (the default allows two) the stalled problem forgets its curvature
    # pairs once and goes on from the preconditioned gradient: a lower energy, and the run
    # still ends by a stopping rule, not by max_iterations
    restarted = minimise(make("restart"), x0, SolverSettings(), None, 0)
    assert restarted.reasons[0] == "converged after 1 restart"
    assert float(strict.f[0]) <= float(restarted.f[0]) < float(stalled.f[0]) - 1e-5
    assert int(restarted.iterations[0]) < SolverSettings().max_iterations


def test_gauss_newton_preconditioner_is_the_frozen_metric_hessian():
    """H0^-1 of the preconditioner equals the autograd Hessian of the energy with G frozen
    at the samples; a problem with a non-positive-definite G falls back to H0 = I."""
    from geodesic_transfer.geodesics.energy import gauss_newton_preconditioner
    from geodesic_transfer.geodesics.spline import spline_basis

    K, d, N = 4, 3, 16
    g = torch.Generator().manual_seed(0)
    A = torch.randn(N, d, d, generator=g, dtype=torch.float64)
    G = (A @ A.transpose(-1, -2) + 0.5 * torch.eye(d, dtype=torch.float64))[None]  # (1, N, d, d)
    _, A1, _ = spline_basis(K, (torch.arange(N, dtype=torch.float64) + 0.5) / N)
    ends = torch.randn(2, d, generator=g, dtype=torch.float64)

    def energy(c):
        knots = torch.cat([ends[:1], c.reshape(K, d), ends[1:]], 0)
        qd = A1 @ knots
        return 0.5 * torch.einsum("ki,kij,kj->", qd, G[0], qd) / N

    H = torch.autograd.functional.hessian(energy, torch.zeros(K * d, dtype=torch.float64))
    apply = gauss_newton_preconditioner(A1[:, 1:-1], torch.full((N,), 1.0 / N, dtype=torch.float64))
    v = torch.randn(1, K * d, generator=g, dtype=torch.float64)
    assert torch.allclose(apply(v, G)[0], torch.linalg.solve(H, v[0]), rtol=1e-9, atol=1e-12)
    bad = torch.cat([G, -G])  # the second problem's "metric" is negative definite
    out = apply(torch.cat([v, v]), bad)
    assert torch.allclose(out[1], v[0])


def test_certification_of_a_problem_does_not_depend_on_its_batch():
    """A problem certified in the first round keeps that round's dense check when another
    problem of its batch needs a refinement (it used to be re-checked on the refined grid
    and could then fail, alone certified). Problem A: a straight path through a ball that
    the N = 4 guard samples miss (refined); problem B: a path through a tiny ball between
    the first round's dense samples (certified alone)."""
    from geodesic_transfer.metrics.base import EuclideanMetric

    centers = torch.tensor([[0.0625, 0.0], [1 / 80, 10.0]], dtype=torch.float64)
    radii = torch.tensor([0.04, 0.005], dtype=torch.float64)
    metric = EuclideanMetric(2) + ConfigurationSpaceBall(centers, radii, make_barrier("inv", sigma=1e-8), floor=1e-4)
    a = (torch.tensor([0.0, 0.0], dtype=torch.float64), torch.tensor([1.0, 0.0], dtype=torch.float64))
    b = (torch.tensor([0.0, 10.0], dtype=torch.float64), torch.tensor([1.0, 10.0], dtype=torch.float64))
    settings = SolverSettings(num_control_points=3, num_samples=4, initial_perturbation=0.0, refinements=1)
    alone = solve_geodesic(metric, b[0], b[1], settings)
    both = solve_geodesic(metric, torch.stack([a[0], b[0]]), torch.stack([a[1], b[1]]), settings)
    assert "(N = 8)" in both.reasons[0]  # A was refined
    # ... and certified on 10 x the refined N: its clearance is the exact one on 81 samples
    t81 = torch.linspace(0.0, 1.0, 10 * 8 + 1, dtype=torch.float64)
    exact = metric.terms[1].region_distances(both.spline.problem(0).positions(t81)[0]).min()
    assert float(both.min_clearance["configuration"][0]) == pytest.approx(float(exact), abs=1e-12)
    assert bool(alone.certified[0]) and bool(both.certified[1])
    assert float(both.energy[1]) == pytest.approx(float(alone.energy[0]), rel=1e-12)
    assert float(both.min_clearance["configuration"][1]) == pytest.approx(
        float(alone.min_clearance["configuration"][0]), rel=1e-12
    )


def test_adaptive_integration_refuses_a_bad_initial_step(planar):
    M = KineticEnergyMetric(planar)
    q0, qd0 = torch.zeros(1, 2, dtype=torch.float64), torch.ones(1, 2, dtype=torch.float64)
    for bad in (-0.1, 0.0, float("nan")):
        with pytest.raises(SolverError, match="initial_step must be a finite number > 0"):
            integrate_adaptive(M, q0, qd0, duration=1.0, initial_step=bad)


def test_screened_line_search_is_the_halving_search_with_fewer_evaluations():
    """minimise with a screen that names the trial steps the energy will refuse (here: inside
    a ball around each problem's target, for most problems) takes the same steps as without
    it, problem by problem in a batch, also where the line search runs out of trial steps:
    each skipped step stands for exactly one refused evaluation."""
    from dataclasses import replace

    from geodesic_transfer.geodesics.lbfgs import minimise

    def run(seed: int, max_line_search: int, screening: bool):
        g = torch.Generator().manual_seed(seed)
        B, n = 7, 5
        target = 3 * torch.randn(B, n, generator=g, dtype=torch.float64)
        centers = target + 0.3 * torch.randn(B, n, generator=g, dtype=torch.float64)
        radii = 0.5 + torch.rand(B, generator=g, dtype=torch.float64)
        weights = 0.1 + 10 * torch.rand(B, n, generator=g, dtype=torch.float64)
        x0 = centers + 2 * radii[:, None] * torch.nn.functional.normalize(torch.randn(B, n, generator=g), dim=-1)
        guarded = torch.rand(B, generator=g) < 0.75
        evaluations, skipped = torch.zeros(B, dtype=torch.long), torch.zeros(B, dtype=torch.long)

        def refused(x, b):
            return guarded[b] & (torch.linalg.norm(x - centers[b], dim=-1) <= radii[b])

        def energy(x, idx):
            evaluations[idx] += 1
            x_ = x.detach().requires_grad_(True)
            with torch.enable_grad():
                E = (weights[idx] * (x_ - target[idx]) ** 2).sum(-1) + 0.1 * (x_**4).sum(-1)
            return (
                torch.where(refused(x, idx), torch.inf, E.detach()),
                lambda: torch.autograd.grad(E.sum(), x_)[0],
                None,
            )

        def screen(c, p, step, idx, limit):
            halvings = torch.arange(int(limit.max()), dtype=step.dtype)
            trials = c[:, None] + (step[:, None] * torch.pow(2.0, -halvings))[..., None] * p[:, None]
            skip = (refused(trials, idx[:, None]) & (halvings < limit[:, None])).long().cumprod(1).sum(1)
            skipped[idx] += skip
            return skip

        settings = replace(SolverSettings(), max_line_search=max_line_search, max_iterations=60)
        result = minimise(energy, x0, settings, None, 0, screen=screen if screening else None)
        return result, evaluations, skipped

    out_of_steps = skips = 0
    for seed in range(8):
        for max_line_search in (2, 6, 25):
            fast, evaluated, skipped = run(seed, max_line_search, True)
            plain, evaluated_plain, _ = run(seed, max_line_search, False)
            assert torch.equal(fast.x, plain.x) and torch.equal(fast.f, plain.f)
            assert torch.equal(fast.iterations, plain.iterations) and fast.reasons == plain.reasons
            assert torch.equal(evaluated + skipped, evaluated_plain)
            out_of_steps += sum("no further descent" in r for r in fast.reasons)
            skips += int(skipped.sum())
    assert skips > 100 and out_of_steps > 0


def test_line_search_skips_steps_its_suspect_refuses_without_changing_the_path(monkeypatch):
    """The backtracking skips the trial steps that the guard's last refusal (its suspect)
    still refuses, found by one check of that configuration at all the next steps at once,
    instead of evaluating them one by one: the same accepted steps, so the same path bit for
    bit, with fewer guard calls. The table scene's inverse barrier from the M geodesic
    presses against the self-collision guard margin, as in use."""
    from dataclasses import replace

    from geodesic_transfer.benchmarks.suite import load_shipped_experiment
    from geodesic_transfer.geodesics.constraints import Constraints
    from geodesic_transfer.pipeline import experiment
    from geodesic_transfer.pipeline.variants import build_metric

    config = load_shipped_experiment("table", mesh_check=False)
    scene = experiment.prepare_scene(config, log=lambda message: None)
    settings = experiment.solver_settings(config)
    q_start, q_goal = scene.keys.q[:-1], scene.keys.q[1:]

    def metric(name):
        return build_metric(scene.arm, config.variants[name], scene.self_provider, scene.obstacle_provider)

    start = solve_geodesic(metric("kinetic"), q_start, q_goal, settings).spline.control_points
    violation, refusals = Constraints.violation, Constraints.suspect_refusals

    def solve(screening: bool):
        calls = {"guard": 0, "screens": 0}

        def counted_violation(self, *args, **kwargs):
            calls["guard"] += 1
            return violation(self, *args, **kwargs)

        def screened(self, *args, cheapest=False):
            refused = refusals(self, *args, cheapest=cheapest)
            if not cheapest:  # the guard's own suspect check; the line search asks with cheapest
                return refused
            calls["screens"] += 1
            return refused if screening else torch.zeros_like(refused)  # else: skip nothing

        monkeypatch.setattr(Constraints, "violation", counted_violation)
        monkeypatch.setattr(Constraints, "suspect_refusals", screened)
        inv = replace(settings, starts=1)
        return solve_geodesic(metric("inv"), q_start, q_goal, inv, initial_control_points=start), calls

    fast, with_screening = solve(True)
    plain, without = solve(False)
    assert torch.equal(fast.spline.control_points, plain.spline.control_points)
    assert torch.equal(fast.energy, plain.energy) and torch.equal(fast.iterations, plain.iterations)
    assert bool(fast.certified.all()) and fast.reasons == plain.reasons
    # the work of the shipped table solve, which the 1 s benchmark target rests on: 38
    # iterations to E = 185.1 on the project's machines (bounds with room for another CPU's
    # rounding, which can lead this rough energy into a neighbouring minimum)
    assert int(fast.iterations[0]) <= 60 and float(fast.energy[0]) < 200.0
    print(f"\nguard calls {with_screening['guard']} with screening, {without['guard']} without")
    assert with_screening["screens"] > 0
    assert with_screening["guard"] < 0.75 * without["guard"]
