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

Each problem is solved as a one-geodesic experiment with every strict variant (log, inv,
inv_pow, compact) and ``certify: {geometry: mesh}``: the solver's sample check, then the
continuous certificate on the URDF meshes. A run SUCCEEDS when both pass. A VIOLATION is a
path the sample check certified on which the continuous mesh check finds a configuration
inside a region; UNPROVEN, one whose only findings are intervals it could not prove.
"""

from __future__ import annotations

import json
import math
import re
import time
from collections import Counter

import numpy as np
import torch

from geodesic_transfer.collision.obstacles import base_from_world
from geodesic_transfer.collision.other_arm import other_arm
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.errors import GeodesicTransferError, SolverError
from geodesic_transfer.pipeline.experiment import run_experiment
from geodesic_transfer.robot.registry import load_robot

STRICT_VARIANTS = {
    "log": {"metric": "barrier", "barrier": "log", "sigma": 1.0},
    "inv": {"metric": "barrier", "barrier": "inv", "sigma": 1.0},
    "inv_pow": {"metric": "barrier", "barrier": "inv_pow", "sigma": 1.0, "n": 2},
    "compact": {"metric": "barrier", "barrier": "compact", "sigma": 1.0, "d0": 0.2},
}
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


def run_fuzz(problems: int, seed: int = 0, variants=tuple(STRICT_VARIANTS), log=lambda message: None) -> dict:
    """Solve and certify ``problems`` random problems (see the module docstring); JSON-able summary."""
    started = time.perf_counter()
    arm, model = load_robot("armar6", "right"), load_collision_model()
    outcome: dict[str, Counter] = {v: Counter() for v in variants}
    reasons: Counter = Counter()
    clearance, jl_clearance, ratio, solve_s, cert_s = [], [], [], [], []
    violations = []
    for i in range(problems):
        config = fuzz_problem(i, seed, arm, model)
        config["variants"] = {v: STRICT_VARIANTS[v] for v in variants}
        try:
            result = run_experiment(load_experiment(config), log=lambda message: None)
        except SolverError as error:  # (a refused config is a fault of the fuzz: it propagates)
            for v in variants:
                outcome[v]["failure"] += 1
                reasons[f"{v}: {_reason(error)}"] += 1
            log(f"fuzz {i}: error {error}")
            continue
        line = []
        for v, res in result.variants.items():
            cc = res.scores
            solve, cert = float(cc["solve_seconds"]), float(cc["continuous_seconds"])
            solve_s.append(solve)
            cert_s.append(cert)
            ratio.append(cert / solve if solve > 0 else float("nan"))
            if not cc["sample_certified"]:
                outcome[v]["failure"] += 1
                for r in dict.fromkeys(res.reasons) or ("not certified by the sample check",):
                    reasons[f"{v}: {_reason(r)}"] += 1
                line.append(f"{v} failed")
            elif cc["continuous_violations"]:
                outcome[v]["violation"] += 1
                violations.append({"problem": i, "variant": v, "findings": list(res.reasons)[-3:]})
                line.append(f"{v} VIOLATION")
            elif not cc["continuous_certified"]:
                outcome[v]["unproven"] += 1
                reasons[f"{v}: unproven: {_reason(res.reasons[-1] if res.reasons else '')}"] += 1
                line.append(f"{v} unproven")
            else:
                outcome[v]["success"] += 1
                clearance.append(cc["continuous_clearance_m"])
                jl_clearance.append(cc["continuous_joint_margin_rad"])
                line.append(f"{v} ok")
        log(f"fuzz {i}: {len(config['scene']['obstacles'])} obstacles; " + ", ".join(line))
        if (i + 1) % 10 == 0 and i + 1 < problems:  # a long run's partial summary, in the log
            partial = _summary(
                i + 1,
                seed,
                variants,
                outcome,
                violations,
                reasons,
                clearance,
                jl_clearance,
                ratio,
                solve_s,
                cert_s,
                started,
            )
            log(f"fuzz partial: {json.dumps(partial)}")
    return _summary(
        problems, seed, variants, outcome, violations, reasons, clearance, jl_clearance, ratio, solve_s, cert_s, started
    )


def _summary(
    problems, seed, variants, outcome, violations, reasons, clearance, jl_clearance, ratio, solve_s, cert_s, started
) -> dict:
    runs = problems * len(variants)
    total: Counter[str] = Counter()
    for c in outcome.values():
        total.update(c)
    return {
        "problems": problems,
        "seed": seed,
        "variants": list(variants),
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
        "seconds": time.perf_counter() - started,
    }
