"""Fuzz benchmark: random problems, every strict variant, continuous mesh certification.

Problem i of seed s draws, from ``numpy.random.default_rng([s, i])``:

* the held LEFT arm uniform within its limits;
* a start uniform within the right arm's limits (shrunk by 10 % of each range) and a goal
  start + N(0, 0.5^2) rad per joint (clipped into the same box), both at >= 3 cm capsule
  distance from every kept self-collision pair (the held arm included) and every obstacle;
* 1-4 obstacles (sphere r 3-8 cm, box sides 4-15 cm at a random orientation, capsule
  length 10-30 cm radius 2-5 cm, the type uniform) centred near the straight joint path: at
  a random link (forearm, wrist or hand) at a random t in [0.25, 0.75] of the straight line,
  shifted 0-12 cm in a random direction, pushed out along that direction while it comes
  within 3 cm of the start or goal configuration (dropped after 10 pushes, and another drawn).

Each problem is solved as a one-geodesic experiment with every strict variant
(:data:`STRICT_VARIANTS`: the shipped default ``inv``, the paper's ``inv_paper``, ``inv_pow``,
the absolute ``compact`` and ``log`` with its influence distance; those continued from M's
geodesic get M's solve first, which is not scored) and ``certify: {geometry: mesh}``: the
solver's sample check, then the continuous certificate on the URDF meshes. A run SUCCEEDS when
both pass. A VIOLATION is a path the sample check certified on which the continuous mesh check
finds a configuration inside a region; UNPROVEN, one whose only findings are intervals it
could not prove.

Problems run as Ray tasks (``workers`` at a time, one torch thread each) or, with one worker,
in this process; each problem's record is appended to a JSON-lines file as it finishes, so a
run that is stopped resumes where it stopped (records of another seed or variant set are
refused, not mixed).
"""

from __future__ import annotations

import json
import math
import re
import time
from collections import Counter
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
import ray
import torch

from geodesic_transfer.collision.obstacles import base_from_world
from geodesic_transfer.collision.other_arm import other_arm
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.config.strict import load_yaml
from geodesic_transfer.errors import GeodesicTransferError, SolverError
from geodesic_transfer.files import write_atomic
from geodesic_transfer.pipeline.batch import start_ray
from geodesic_transfer.pipeline.experiment import run_experiment
from geodesic_transfer.resources import TRANSFER_CONFIG, shipped_config
from geodesic_transfer.robot.registry import load_robot
from geodesic_transfer.runtime import configure_threads

STRICT_VARIANTS = {
    # the shipped default, as configs/transfer.yaml defines it (compact inverse barrier
    # relative to M, continued from M's geodesics)
    "inv": load_yaml(shipped_config(TRANSFER_CONFIG))["variants"]["inv"],
    # the paper's setting: sigma / d per region pair, from M's geodesic
    "inv_paper": {"metric": "barrier", "barrier": "inv", "sigma": 1.0, "initial_guess": "kinetic"},
    "inv_pow": {"metric": "barrier", "barrier": "inv_pow", "sigma": 1.0, "n": 2},
    "compact": {"metric": "barrier", "barrier": "compact", "sigma": 1.0, "d0": 0.2},
    # the logarithmic barrier, zero from 1 rad / 1 m on (as-is it is negative there: no metric)
    "log": {"metric": "barrier", "barrier": "log", "sigma": 1.0, "d0": 1.0},
}
_START = "kinetic"  # the M geodesic that continued variants start from (solved, not scored)
OUTCOMES = ("success", "failure", "violation", "unproven")
CLEAR = 0.03  # m: start, goal and obstacles keep this capsule distance
NEAR_LINKS = ("arm_t67_r1", "arm_t8_r1", "hand_fixed_r1")


def _world(arm, p_base: torch.Tensor) -> list[float]:
    h = torch.cat([p_base, torch.ones(1, dtype=p_base.dtype)])
    return [round(float(x), 5) for x in torch.linalg.solve(base_from_world(arm), h)[:3]]


def _obstacle(rng, kind: str, center: np.ndarray) -> dict:
    if kind == "sphere":
        return {"type": "sphere", "center": center.tolist(), "radius": float(rng.uniform(0.03, 0.08))}
    if kind == "box":
        return {
            "type": "box",
            "center": center.tolist(),
            "size": rng.uniform(0.04, 0.15, 3).tolist(),
            "rpy": rng.uniform(-math.pi, math.pi, 3).tolist(),
        }
    u = rng.normal(size=3)
    u *= 0.5 * rng.uniform(0.1, 0.3) / np.linalg.norm(u)
    return {
        "type": "capsule",
        "a": (center - u).tolist(),
        "b": (center + u).tolist(),
        "radius": float(rng.uniform(0.02, 0.05)),
    }


def fuzz_problem(index: int, seed: int = 0, arm=None, model=None) -> dict:
    """The experiment config (a mapping) of problem ``index`` (see the module docstring)."""
    arm = arm or load_robot("armar6", "right")
    model = model or load_collision_model()
    rng = np.random.default_rng([seed, index])
    left = other_arm(arm)
    lo, hi = arm.lower.numpy(), arm.upper.numpy()
    inner_lo, inner_hi = lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo)
    for _ in range(100):
        held = left.lower.numpy() + (left.upper.numpy() - left.lower.numpy()) * rng.uniform(size=left.dof)
        provider = SelfCollisionProvider(arm, model, other_arm_q=held.tolist())
        ends: list[np.ndarray] = []
        for _ in range(200):
            q = (
                rng.uniform(inner_lo, inner_hi)
                if not ends
                else np.clip(ends[0] + rng.normal(0, 0.5, arm.dof), inner_lo, inner_hi)
            )
            if float(provider.signed_distances(torch.tensor(q)[None]).min()) > CLEAR:
                ends.append(q)
                if len(ends) == 2:
                    break
        if len(ends) == 2:
            break
    else:  # pragma: no cover - the draw succeeds within a few tries
        raise GeodesicTransferError(f"fuzz problem {index}: no collision-free start and goal found")
    start, goal = ends
    obstacles: list[dict] = []
    both = torch.tensor(np.stack([start, goal]))
    wanted = int(rng.integers(1, 5))
    for k in range(10 * wanted):  # draws until `wanted` obstacles are placed (a few may be dropped)
        if len(obstacles) == wanted:
            break
        kind = ("sphere", "box", "capsule")[int(rng.integers(3))]
        link = NEAR_LINKS[int(rng.integers(len(NEAR_LINKS)))]
        t = rng.uniform(0.25, 0.75)
        T = arm.link_transforms(torch.tensor(start + t * (goal - start))[None])[0, arm.link_index(link)]
        body = model.body(link)
        p = T[:3, :3] @ torch.tensor(0.5 * (body.a + body.b)) + T[:3, 3]
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        centre = np.array(_world(arm, p)) + direction * rng.uniform(0.0, 0.12)
        shape = _obstacle(rng, kind, centre)
        for _ in range(10):
            if float(ObstacleProvider(arm, model, [shape]).signed_distances(both).min()) > CLEAR:
                obstacles.append({**shape, "name": f"{kind}{k}"})
                break
            centre = centre + 0.05 * direction
            shape = _obstacle(np.random.default_rng([seed, index, k]), kind, centre)
    return {
        "name": f"fuzz_{seed}_{index}",
        "robot": {"name": "armar6", "arm": "right", "other_arm": [round(float(x), 6) for x in held]},
        "scene": {
            "start": {"joints": [round(float(x), 6) for x in start]},
            "goal": {"joints": [round(float(x), 6) for x in goal]},
            "duration": 2.0,
            "obstacles": obstacles,
        },
        "variants": {},
        "evaluation": {"mesh_check": False},
        "timing": "human",  # paths only: no retiming within the limits
        "certify": {"geometry": "mesh"},
    }


def _reason(text: object) -> str:
    """A reason with its numbers masked, so that like failures group together."""
    return re.sub(r"\d+(\.\d+)?(e[-+]?\d+)?", "#", str(text))[:160]


def _stats(values) -> dict:
    v = np.asarray(values, dtype=np.float64)
    if not len(v):
        return {"count": 0}
    q = np.percentile(v, [0, 5, 50, 95, 100])
    return {
        "count": int(len(v)),
        "min": q[0],
        "p5": q[1],
        "median": q[2],
        "p95": q[3],
        "max": q[4],
        "mean": float(v.mean()),
    }


_MODELS: dict = {}  # the arm and collision model of this process, loaded once


def solve_problem(index: int, seed: int, variants: Iterable[str]) -> dict:
    """Solve and certify problem ``index`` with ``variants``; its record (JSON-able): per
    variant the outcome (one of :data:`OUTCOMES`), its reasons, solve and certificate seconds,
    and the proven clearances of a success."""
    configure_threads()
    if not _MODELS:
        _MODELS.update(arm=load_robot("armar6", "right"), model=load_collision_model())
    names = list(variants)
    config = fuzz_problem(index, seed, _MODELS["arm"], _MODELS["model"])
    wanted = {v: STRICT_VARIANTS[v] for v in names}
    start = {_START: {"metric": "kinetic"}} if any(v.get("initial_guess") == _START for v in wanted.values()) else {}
    config["variants"] = {**start, **wanted}
    record: dict = {"problem": index, "seed": seed, "obstacles": len(config["scene"]["obstacles"]), "variants": {}}
    try:
        result = run_experiment(load_experiment(config), log=lambda message: None)
    except SolverError as error:  # (a refused config is a fault of the fuzz: it propagates)
        record["variants"] = {v: {"outcome": "failure", "reasons": [_reason(error)]} for v in names}
        return record
    for v in names:
        res = result.variants[v]
        cc = res.scores
        run: dict[str, object] = {"solve_s": float(cc["solve_seconds"]), "certify_s": float(cc["continuous_seconds"])}
        if not cc["sample_certified"]:
            run["outcome"] = "failure"
            run["reasons"] = [_reason(r) for r in dict.fromkeys(res.reasons)] or ["not certified by the sample check"]
        elif cc["continuous_violations"]:
            run["outcome"], run["findings"] = "violation", list(res.reasons)[-3:]
        elif not cc["continuous_certified"]:
            run["outcome"] = "unproven"
            run["reasons"] = [f"unproven: {_reason(res.reasons[-1] if res.reasons else '')}"]
        else:
            run["outcome"] = "success"
            run["clearance_m"] = float(cc["continuous_clearance_m"])
            run["joint_margin_rad"] = float(cc["continuous_joint_margin_rad"])
        record["variants"][v] = run
    return record


def summarize(records: list[dict], seed: int, variants: Iterable[str], seconds: float) -> dict:
    """The fuzz report of ``records`` (see :func:`run_fuzz`)."""
    names = list(variants)
    outcome: dict[str, Counter] = {v: Counter() for v in names}
    reasons: Counter = Counter()
    clearance, jl_clearance, ratio, solve_s, cert_s, violations = [], [], [], [], [], []
    for record in records:
        for v in names:
            run = record["variants"][v]
            outcome[v][run["outcome"]] += 1
            for r in run.get("reasons", []):
                reasons[f"{v}: {r}"] += 1
            if run["outcome"] == "violation":
                violations.append({"problem": record["problem"], "variant": v, "findings": run["findings"]})
            if "solve_s" in run:
                solve_s.append(run["solve_s"])
                cert_s.append(run["certify_s"])
                ratio.append(run["certify_s"] / run["solve_s"] if run["solve_s"] > 0 else float("nan"))
            if run["outcome"] == "success":
                clearance.append(run["clearance_m"])
                jl_clearance.append(run["joint_margin_rad"])
    problems, runs = len(records), len(records) * len(names)
    total: Counter[str] = Counter()
    for c in outcome.values():
        total.update(c)
    return {
        "problems": problems,
        "seed": seed,
        "variants": names,
        "runs": runs,
        "success_rate": total["success"] / runs if runs else float("nan"),
        "per_variant": {
            v: {"success_rate": c["success"] / problems if problems else float("nan"), **c} for v, c in outcome.items()
        },
        "violations_found": total["violation"],
        "violations": violations,
        "unproven": total["unproven"],
        "clearance_m": _stats(clearance),
        "joint_limit_clearance_rad": _stats(jl_clearance),
        "failure_reasons": dict(reasons.most_common()),
        "certification_cost": {
            "ratio_to_solve": _stats([r for r in ratio if math.isfinite(r)]),
            "total_ratio": sum(cert_s) / sum(solve_s) if sum(solve_s) else float("nan"),
            "certify_seconds": _stats(cert_s),
            "solve_seconds": _stats(solve_s),
        },
        "seconds": seconds,
    }


def _earlier(records_file: Path | None, seed: int, names: list[str]) -> dict[int, dict]:
    """The records an earlier run of the same seed and variants left in ``records_file``."""
    if records_file is None or not records_file.exists():
        return {}
    done = {}
    for number, line in enumerate(records_file.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:  # a line cut off by a killed run: solved again
            continue
        if record.get("seed") != seed or sorted(record.get("variants", {})) != sorted(names):
            raise GeodesicTransferError(
                f"{records_file}:{number}: a record of seed {record.get('seed')} with variants "
                f"{sorted(record.get('variants', {}))}, not of this run (seed {seed}, variants "
                f"{sorted(names)}); give another --records file or remove this one."
            )
        done[int(record["problem"])] = record
    return done


def run_fuzz(
    problems: int,
    seed: int = 0,
    variants: Iterable[str] = tuple(STRICT_VARIANTS),
    workers: int = 1,
    records_file: str | Path | None = None,
    log: Callable[[str], None] = lambda message: None,
) -> dict:
    """Solve and certify problems 0 .. ``problems`` - 1 (see the module docstring); returns the
    JSON-able report: success rate (overall and per variant), violations, unproven runs,
    clearance distributions, failure reasons grouped, the certificate's cost relative to the
    solve. ``workers`` > 1 runs the problems as Ray tasks on a local Ray of that many CPUs;
    ``records_file`` keeps each problem's record and lets a stopped run resume."""
    names = list(variants)
    unknown = [v for v in names if v not in STRICT_VARIANTS]
    if unknown:
        raise GeodesicTransferError(f"fuzz variants {unknown}: choose from {sorted(STRICT_VARIANTS)}.")
    started = time.perf_counter()
    path = None if records_file is None else Path(records_file)
    records = _earlier(path, seed, names)
    todo = [i for i in range(problems) if i not in records]
    if records:
        log(f"fuzz: {problems - len(todo)} of {problems} problems already solved in {path}")

    def finished(record: dict) -> None:
        records[record["problem"]] = record
        if path is not None:
            with path.open("a") as f:
                f.write(json.dumps(record) + "\n")
        runs = ", ".join(f"{v} {r['outcome']}" for v, r in record["variants"].items())
        log(f"fuzz {record['problem']}: {record['obstacles']} obstacles; {runs}")
        if len(records) % 10 == 0 and len(records) < problems:  # a long run's partial summary
            log(f"fuzz partial: {json.dumps(summarize(list(records.values()), seed, names, 0.0))}")

    if workers > 1 and todo:
        _on_ray(todo, seed, names, workers, finished)
    else:
        for i in todo:
            finished(solve_problem(i, seed, names))
    ordered = [records[i] for i in range(problems)]
    if path is not None:  # in problem order, once complete
        write_atomic(path, "".join(json.dumps(r) + "\n" for r in ordered))
    report = summarize(ordered, seed, names, time.perf_counter() - started)
    report["workers"] = workers
    return report


def _on_ray(todo: list[int], seed: int, names: list[str], workers: int, finished) -> None:
    running = start_ray(None, workers)
    task = ray.remote(num_cpus=1, max_retries=2)(solve_problem)  # a problem is solved again where a worker died
    queue: list[int] = list(reversed(todo))
    pending: list[ray.ObjectRef] = []
    try:
        while queue or pending:
            while queue and len(pending) < running:
                pending.append(task.remote(queue.pop(), seed, names))
            ready, pending = ray.wait(pending, num_returns=1)
            finished(ray.get(ready[0]))
    finally:
        ray.shutdown()
