"""How much a solved geodesic depends on its initial guess.

The energy of a barrier metric is not convex and not smooth everywhere: the rank-one terms
change direction where the closest features of two bodies switch, the damped pseudo-inverse
direction J^T (J J^T + mu^2 I)^-1 n turns within ~mu of a singular relative Jacobian, and a
strict barrier variant runs against the line-search guard. The solver then stops in one of
several local minima, and which one can depend on a perturbation of the initial guess far
below anything a user would notice. This benchmark makes that visible: it solves one scene's
variant from several values of ``SolverSettings.initial_perturbation`` (the size of the bend
that breaks the symmetry of the straight-line guess, default 1e-3) and reports, per run, the
final energy, the Riemannian length with respect to M alone (l_M, as in the scores), the
iterations, certification and time, and the spread of the energies. A variant that continues
from another (``initial_guess``) solves that one first from the same perturbation.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

import torch

from geodesic_transfer.config.experiment import continuation_sources
from geodesic_transfer.config.loading import load_shipped_experiment
from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.geodesics.bvp import solve_geodesic
from geodesic_transfer.metrics import KineticEnergyMetric
from geodesic_transfer.pipeline.experiment import prepare_scene, solver_settings
from geodesic_transfer.pipeline.variants import build_metric

PERTURBATIONS = (0.5e-3, 0.8e-3, 1e-3, 1.2e-3, 2e-3)


def kinetic_length(arm, solution, samples: int = 2001) -> float:
    """l_M = integral of sqrt(qd^T M(q) qd) dt of the solved spline(s) on [0, 1], summed."""
    t = torch.linspace(0.0, 1.0, samples, dtype=torch.float64)
    q, qd = solution.spline.positions(t), solution.spline.velocities(t)
    weights = torch.full((samples,), 1.0 / (samples - 1), dtype=torch.float64)
    weights[[0, -1]] *= 0.5  # trapezoid rule
    with torch.no_grad():
        return float(KineticEnergyMetric(arm).curve_length(q, qd, weights).sum())


def energy_spread(name: str = "table", variant: str = "inv", perturbations=PERTURBATIONS) -> dict:
    """Solve variant ``variant`` of the shipped single-geodesic scene ``<name>`` once per
    initial perturbation; returns the runs and the min / median / max final energy."""
    config = load_shipped_experiment(name, mesh_check=False)
    if config.scene.motion is not None:
        raise ConfigFileError(f"energy_spread needs a single-geodesic scene; '{name}' transfers a motion file.")
    if variant not in config.variants or config.variants[variant].metric == "collision_ik":
        raise ConfigFileError(f"'{name}' has no geodesic variant '{variant}' (it has {', '.join(config.variants)}).")
    scene = prepare_scene(config, log=lambda message: None)
    arm, keys = scene.arm, scene.key_configurations
    sources = continuation_sources(config.initial_guesses, variant)  # nearest first
    metrics = {
        v: build_metric(arm, config.variants[v], scene.self_provider, scene.obstacle_provider)
        for v in (variant, *sources)
    }
    base = solver_settings(config)
    runs = []
    for perturbation in perturbations:
        settings = replace(base, initial_perturbation=perturbation)
        guess, source_seconds = None, 0.0
        for v in reversed(sources):  # the perturbation bends the first solve's straight line
            start = time.perf_counter()
            source = solve_geodesic(metrics[v], keys.q[:-1], keys.q[1:], settings, initial_control_points=guess)
            guess = source.spline.control_points
            source_seconds += time.perf_counter() - start
        start = time.perf_counter()
        solution = solve_geodesic(metrics[variant], keys.q[:-1], keys.q[1:], settings, initial_control_points=guess)
        seconds = time.perf_counter() - start
        runs.append(
            {
                "initial_perturbation": perturbation,
                "energy": round(float(solution.energy.sum()), 3),
                "length_kinetic": round(kinetic_length(arm, solution), 4),
                "iterations": int(solution.iterations.max()),
                "certified": bool(solution.certified.all()),
                "reason": solution.reasons[0],
                "seconds": round(seconds, 3),
                "initial_guess_seconds": round(source_seconds, 3),  # the solves it continues from
            }
        )
    energies = [r["energy"] for r in runs]
    return {
        "scene": name,
        "variant": variant,
        "runs": runs,
        "energy_min": min(energies),
        "energy_median": statistics.median(energies),
        "energy_max": max(energies),
        "seconds_median": round(statistics.median(r["seconds"] for r in runs), 3),
        "initial_guess": sources,  # the variants it continues from, nearest first (none: straight line)
    }
