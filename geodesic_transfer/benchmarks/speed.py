"""Speed figures of ``geodesic-transfer benchmark`` (its ``speed`` section), each a median
over repeats in one process, with the plain reference where one applies:

* ``reference``: the same problems (M + inverse-barrier joint limits + one hand sphere,
  K = 8, N = 64) solved by :func:`solve_geodesic` and by the textbook solver of
  :mod:`~geodesic_transfer.benchmarks.reference`; seconds per geodesic and their ratio;
* ``table_inv``: the table scene's default strict variant from its M start (M's solve
  included); ``transfers``: a motion's three variants kinetic, exp and inv;
* ``energy_gradient``: one energy evaluation with gradient of the table metric at 32
  samples, with the active set of its compact barrier and with every region evaluated;
* ``throughput``: geodesics per second of the table metric at several batch sizes
  (problems: the table's end points moved by up to 0.02 rad and clear of every region by
  1 mm, from their M geodesics).
"""

from __future__ import annotations

import contextlib
import statistics
import time
from collections.abc import Callable
from dataclasses import replace
from typing import TypeVar

import torch

from geodesic_transfer.benchmarks import geodesic as geodesic_bench
from geodesic_transfer.benchmarks.reference import ReferenceArm, bspline_basis, solve_reference
from geodesic_transfer.config.loading import load_shipped_experiment
from geodesic_transfer.geodesics.bvp import SolverSettings, solve_geodesic
from geodesic_transfer.geodesics.constraints import constraints_from_metric
from geodesic_transfer.geodesics.spline import spline_basis
from geodesic_transfer.metrics.task_space import TaskSpaceRegionMetric
from geodesic_transfer.pipeline.experiment import prepare_scene, run_experiment, solver_settings
from geodesic_transfer.pipeline.variants import build_metric
from geodesic_transfer.robot import load_robot

SPHERE_RADIUS = 0.06 + 0.10  # hand sphere + obstacle sphere of geodesic_bench.metric_for


T = TypeVar("T")


def _median_time(fn: Callable[[], T], repeats: int) -> tuple[float, T]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def reference_ratio(problems: int = 6, repeats: int = 3, seed: int = 0) -> dict:
    """Project vs reference seconds per geodesic on the same problems (end points clear of
    the sphere), medians over ``repeats`` per problem, then over problems."""
    arm = load_robot("armar6", "right")
    ref = ReferenceArm(arm)
    settings = SolverSettings(num_control_points=8, num_samples=64)
    q0, q1, centers = geodesic_bench.problems(arm, 4 * problems, seed)
    rows = []
    for i in range(len(q0)):
        metric = geodesic_bench.metric_for(arm, centers[i])
        if bool((metric.terms[2].region_distances(torch.stack([q0[i], q1[i]])) <= 0).any()):
            continue
        t_project, sol = _median_time(lambda: solve_geodesic(metric, q0[i], q1[i], settings), repeats)  # noqa: B023
        t_ref, (c_ref, energy_ref) = _median_time(
            lambda: solve_reference(ref, q0[i], q1[i], centers[i], SPHERE_RADIUS),  # noqa: B023
            1,
        )
        dense = bspline_basis(8, torch.linspace(0.0, 1.0, 641, dtype=torch.float64)[:-1])[0]
        path = dense @ torch.cat([q0[i, None], c_ref, q1[i, None]])
        clear = bool((metric.terms[2].region_distances(path) > 0).all() and (metric.terms[1].margins(path) > 0).all())
        rows.append((t_project, t_ref, float(sol.energy[0]), energy_ref, bool(sol.certified[0]), clear))
        if len(rows) == problems:
            break
    project, reference = (statistics.median(r[k] for r in rows) for k in (0, 1))
    return {
        "problems": len(rows),
        "project_s_median": round(project, 4),
        "reference_s_median": round(reference, 4),
        "ratio_reference_over_project": round(reference / project, 2),
        "ratio_median_per_problem": round(statistics.median(r[1] / r[0] for r in rows), 2),
        "project_certified": sum(r[4] for r in rows),
        "reference_clear_at_640_samples": sum(r[5] for r in rows),
        "energy_project_median": round(statistics.median(r[2] for r in rows), 4),
        "energy_reference_median": round(statistics.median(r[3] for r in rows), 4),
        "target_ratio": 8.0,
    }


def _scene(name: str, variants=None, data_dir=None):
    config = load_shipped_experiment(name, mesh_check=False, data_dir=data_dir)
    if variants is not None:
        config = replace(config, variants={v: config.variants[v] for v in variants})
    return config


@contextlib.contextmanager
def every_region(enabled: bool = True):
    """Inside: task-space region terms evaluate every region (no active set), the design the
    active set replaced, for a same-run comparison."""
    active = TaskSpaceRegionMetric.active_below
    if enabled:
        setattr(TaskSpaceRegionMetric, "active_below", property(lambda self: None))  # noqa: B010
    try:
        yield
    finally:
        setattr(TaskSpaceRegionMetric, "active_below", active)  # noqa: B010


def transfer_seconds(name: str, variants=("kinetic", "exp", "inv"), repeats: int = 1, data_dir=None) -> dict:
    """Median solve seconds per variant and of all of them (scoring excluded), certification,
    and the same with every region evaluated (runs alternating)."""
    config = _scene(name, variants, data_dir)
    seconds: dict[str, dict[str, list[float]]] = {"active_set": {}, "every_region": {}}
    certified = {}
    for _ in range(repeats):
        for mode, per_variant in seconds.items():
            with every_region(mode == "every_region"):
                result = run_experiment(config, log=lambda m: None)
            for v, r in result.variants.items():
                per_variant.setdefault(v, []).append(r.scores["solve_seconds"])
                certified[f"{mode}/{v}"] = r.scores["certified"]
    out = {}
    for mode, per_variant in seconds.items():
        medians = {v: round(statistics.median(t), 3) for v, t in per_variant.items()}
        out[mode] = {"variant_seconds_median": medians, "all_variants_s": round(sum(medians.values()), 3)}
    return {**out, "certified": certified}


def _table_problem():
    config = _scene("table")
    scene = prepare_scene(config, log=lambda m: None)
    metrics = {
        v: build_metric(scene.arm, config.variants[v], scene.self_provider, scene.obstacle_provider)
        for v in ("kinetic", "inv")
    }
    return scene, metrics, solver_settings(config)


def _from_kinetic(metrics, settings, q_i, q_f):
    kinetic = solve_geodesic(metrics["kinetic"], q_i, q_f, settings)
    start = kinetic.spline.control_points.detach()
    return solve_geodesic(metrics["inv"], q_i, q_f, replace(settings, starts=1), initial_control_points=start)


def table_inv(repeats: int = 3) -> dict:
    scene, metrics, settings = _table_problem()
    q_i, q_f = scene.keys.q[:-1], scene.keys.q[1:]
    seconds, sol = _median_time(lambda: _from_kinetic(metrics, settings, q_i, q_f), repeats)
    return {
        "seconds_median_with_kinetic_start": round(seconds, 3),
        "iterations": int(sol.iterations[0]),
        "energy": round(float(sol.energy[0]), 4),
        "certified": bool(sol.certified.all()),
        "target_s": 0.25,
    }


def energy_gradient(repeats: int = 15) -> dict:
    """ms per energy + gradient of the table metric at its M geodesic's 32 samples."""
    scene, metrics, settings = _table_problem()
    q_i, q_f = scene.keys.q[:-1], scene.keys.q[1:]
    K, N = settings.num_control_points, 32
    c = solve_geodesic(metrics["kinetic"], q_i, q_f, settings).spline.control_points.detach()
    A0, A1, _ = spline_basis(K, (torch.arange(N, dtype=torch.float64) + 0.5) / N)
    weights = torch.full((N,), 1.0 / N, dtype=torch.float64)

    def evaluate():
        x = c.clone().requires_grad_(True)
        knots = torch.cat([q_i[:, None], x, q_f[:, None]], 1)
        energy = metrics["inv"].curve_energy(A0 @ knots, A1 @ knots, weights)
        return torch.autograd.grad(energy.sum(), x)[0]

    times: dict[str, list[float]] = {"active_set": [], "all_regions": []}
    for _ in range(repeats + 2):  # alternating, the first two of each dropped
        for mode in times:
            with every_region(mode == "all_regions"):
                start = time.perf_counter()
                evaluate()
                times[mode].append(time.perf_counter() - start)
    ms = {mode: round(1e3 * statistics.median(t[2:]), 2) for mode, t in times.items()}
    return {"samples": N, "ms_median": ms, "ratio": round(ms["all_regions"] / ms["active_set"], 2), "target_ms": 2.0}


def _synchronize(device) -> None:
    if torch.device(device).type == "cuda":
        torch.cuda.synchronize(device)


def _clear_jitter(q: torch.Tensor, B: int, g: torch.Generator, constraints, size: float = 0.02) -> torch.Tensor:
    """B configurations q (1, d) + uniform noise of +-size rad, each clear of every strict
    region by 1 mm (noise drawn again where not)."""
    out = torch.empty(0, q.shape[1], dtype=q.dtype)
    while len(out) < B:
        x = q.expand(2 * B, -1) + size * (2 * torch.rand(2 * B, q.shape[1], generator=g, dtype=q.dtype) - 1)
        with torch.no_grad():
            margin = torch.stack(list(constraints.clearances(x).values())).min(0).values
        out = torch.cat([out, x[margin > 1e-3]])
    return out[:B]


def throughput(batches=(1, 16, 64, 256), seed: int = 0, device: str | torch.device = "cpu") -> dict:
    """Geodesics per second of the table metric's inv variant (with its M start) per batch,
    the problems on ``device`` (the solver creates its tensors there)."""
    scene, metrics, settings = _table_problem()
    q_i, q_f = scene.keys.q[:-1], scene.keys.q[1:]
    g = torch.Generator().manual_seed(seed)
    out = {}
    clear = constraints_from_metric(metrics["inv"], strict_only=True)
    for B in batches:
        a, b = (_clear_jitter(q, B, g, clear).to(device) for q in (q_i, q_f))
        _synchronize(device)
        start = time.perf_counter()
        sol = _from_kinetic(metrics, settings, a, b)
        _synchronize(device)
        seconds = time.perf_counter() - start
        out[str(B)] = {
            "geodesics_per_s": round(B / seconds, 2),
            "seconds": round(seconds, 3),
            "certified": int(sol.certified.sum()),
        }
    return out


def run(*, data_dir=None, quick: bool = False) -> dict:
    """All speed figures (``quick``: fewer repeats and batches, for a smoke run)."""
    return {
        "torch_threads": torch.get_num_threads(),
        "energy_gradient": energy_gradient(5 if quick else 15),
        "reference": reference_ratio(2 if quick else 6, 1 if quick else 3),
        "table_inv": table_inv(1 if quick else 3),
        "transfers": {
            name: transfer_seconds(name, data_dir=data_dir) for name in (() if quick else ("reaching", "waving_long"))
        },
        "throughput": throughput((1, 4) if quick else (1, 16, 64, 256)),
    }
