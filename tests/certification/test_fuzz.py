"""The fuzz problems and a seeded handful of them solved and certified on the meshes."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from geodesic_transfer.benchmarks.fuzz import CLEAR, OUTCOMES, fuzz_problem, run_fuzz
from geodesic_transfer.collision.other_arm import other_arm
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.errors import GeodesicTransferError
from geodesic_transfer.robot.registry import load_robot


def test_fuzz_problems_are_valid_and_near_the_straight_path():
    arm, model = load_robot("armar6", "right"), load_collision_model()
    left = other_arm(arm)
    kinds, hit = set(), 0
    for i in range(4):
        config = fuzz_problem(i, seed=1, arm=arm, model=model)
        assert config == fuzz_problem(i, seed=1, arm=arm, model=model)  # seeded
        load_experiment({**config, "variants": {"inv": {"metric": "barrier", "barrier": "inv"}}})
        held = torch.tensor(config["robot"]["other_arm"], dtype=torch.float64)
        assert bool(((held >= left.lower) & (held <= left.upper)).all())
        ends = torch.tensor(
            [config["scene"]["start"]["joints"], config["scene"]["goal"]["joints"]], dtype=torch.float64
        )
        assert bool(((ends > arm.lower) & (ends < arm.upper)).all())
        assert float(SelfCollisionProvider(arm, model, other_arm_q=held.tolist()).signed_distances(ends).min()) > CLEAR
        obstacles = config["scene"]["obstacles"]
        assert 1 <= len(obstacles) <= 4
        kinds |= {o["type"] for o in obstacles}
        provider = ObstacleProvider(arm, model, obstacles)
        assert float(provider.signed_distances(ends).min()) > CLEAR
        s = torch.linspace(0, 1, 101, dtype=torch.float64)[:, None]
        hit += float(provider.signed_distances(ends[0] + s * (ends[1] - ends[0])).min()) <= 0.05
    assert kinds == {"sphere", "box", "capsule"}
    assert hit >= 2  # the obstacles lie near (or across) the straight joint path


def test_seeded_fuzz_handful_is_certified_on_the_meshes_and_resumes(tmp_path):
    records = tmp_path / "records.jsonl"
    report = run_fuzz(1, seed=0, variants=("inv_paper", "log"), records_file=records)
    assert report["runs"] == 2 and report["violations_found"] == 0
    for name in ("inv_paper", "log"):  # the log barrier with its influence distance is a metric
        per = report["per_variant"][name]
        assert sum(per.get(k, 0) for k in OUTCOMES) == 1
        assert per.get("success", 0) == 1, report["failure_reasons"]
    assert report["clearance_m"]["min"] > 0
    assert report["certification_cost"]["certify_seconds"]["count"] == 2
    lines = records.read_text().splitlines()
    assert [json.loads(line)["problem"] for line in lines] == [0]
    again = run_fuzz(1, seed=0, variants=("inv_paper", "log"), records_file=records)  # nothing left to solve
    assert again["per_variant"] == report["per_variant"] and again["seconds"] < report["seconds"]
    with pytest.raises(GeodesicTransferError, match="not of this run"):
        run_fuzz(1, seed=1, variants=("inv_paper", "log"), records_file=records)
    with pytest.raises(GeodesicTransferError, match="choose from"):
        run_fuzz(1, variants=("nope",))


@pytest.mark.slow
def test_seeded_fuzz_every_strict_variant():
    report = run_fuzz(5, seed=3, workers=2)  # on a local Ray
    assert report["violations_found"] == 0
    for name in ("inv", "inv_paper", "inv_pow", "compact", "log"):
        assert report["per_variant"][name].get("success", 0) >= 4, report["failure_reasons"]
    assert np.isfinite(report["certification_cost"]["total_ratio"])
