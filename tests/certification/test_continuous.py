"""Continuous certification: curves, reach bounds, tunnelling, excluded pairs."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from geodesic_transfer.certification.continuous import certify_curve
from geodesic_transfer.certification.curves import PiecewiseCubic
from geodesic_transfer.certification.reach import link_reach, shape_extent
from geodesic_transfer.certification.regions import build_regions
from geodesic_transfer.collision.obstacles import base_from_world
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider
from geodesic_transfer.collision.robot_geometry import ExcludedPair, load_collision_model
from geodesic_transfer.geodesics.spline import CubicSpline
from geodesic_transfer.robot.registry import load_robot

F64 = torch.float64
# joint 0 (shoulder) turns 0.8 rad, the rest is held: clear of the body all the way
Q_A = [-0.26573142, 1.75017829, 0.38285473, 0.59338527, 1.12201461, -0.99300882, 0.60165435, -1.25540593]


@pytest.fixture(scope="module")
def arm():
    return load_robot("armar6", "right")


@pytest.fixture(scope="module")
def model():
    return load_collision_model()


@pytest.fixture(scope="module")
def free_regions(arm, model):
    return build_regions(arm, model)


def _certify(curve, regions, arm, times):
    return certify_curve(curve, regions, arm.lower.numpy(), arm.upper.numpy(), arm.joint_names, times)


def test_spline_extrema_and_variation_are_exact():
    g = torch.Generator().manual_seed(1)
    spline = CubicSpline(
        torch.zeros(1, 3, dtype=F64), torch.ones(1, 3, dtype=F64), torch.randn(1, 4, 3, generator=g, dtype=F64)
    )
    curve = PiecewiseCubic.from_spline(spline)
    t = torch.linspace(0, 1, 200001, dtype=F64)
    dense = spline.positions(t)[0].numpy()
    assert np.abs(curve.positions(t.numpy()) - dense).max() < 1e-12
    lo, _, hi, _ = curve.extrema()
    np.testing.assert_allclose(lo, dense.min(0), atol=1e-9)
    np.testing.assert_allclose(hi, dense.max(0), atol=1e-9)
    # total variation over a sub-interval, against the dense sum of |dq|
    tv = curve.variation(np.array([0.2]), np.array([0.7]))[0]
    np.testing.assert_allclose(tv, np.abs(np.diff(dense[40000:140001], axis=0)).sum(0), rtol=1e-6)


def test_reach_bounds_every_point_motion(arm, model):
    """sum_k reach_k |dq_k| bounds how far a body point moves on a straight joint segment."""
    g = torch.Generator().manual_seed(2)
    link = "hand_fixed_r1"
    body = model.body(link)
    reach = link_reach(arm, link, shape_extent(body))
    points = torch.tensor(np.stack([body.a, body.b]), dtype=F64)
    for _ in range(20):
        qa = arm.lower + (arm.upper - arm.lower) * torch.rand(8, generator=g, dtype=F64)
        qb = qa + 0.3 * torch.randn(8, generator=g, dtype=F64)
        T = arm.link_transforms(torch.stack([qa, qb]))[:, arm.link_index(link)]
        moved = (points @ T[1, :3, :3].T + T[1, :3, 3]) - (points @ T[0, :3, :3].T + T[0, :3, 3])
        assert float(moved.norm(dim=1).max()) <= float((torch.tensor(reach) * (qb - qa).abs()).sum())


def _needle_scene(arm, model):
    """A spline (joint 0 turns 0.8 rad) and a 5 mm sphere at the hand's tip at t = 0.5."""
    qa = torch.tensor([Q_A], dtype=F64)
    qb = qa.clone()
    qb[0, 0] += 0.8
    spline = CubicSpline.from_endpoints(qa, qb, 3)
    T = arm.link_transforms(spline.positions(torch.tensor([0.5], dtype=F64))[0])[0, arm.link_index("hand_fixed_r1")]
    tip = T[:3, :3] @ torch.tensor(model.body("hand_fixed_r1").b, dtype=F64) + T[:3, 3]
    world = torch.linalg.solve(base_from_world(arm), torch.cat([tip, torch.ones(1, dtype=F64)]))[:3]
    return spline, [{"type": "sphere", "center": world.tolist(), "radius": 0.005, "name": "needle"}]


def test_tunnelling_spline_passes_the_samples_and_fails_continuously(arm, model):
    spline, needle = _needle_scene(arm, model)
    times = np.linspace(0.0, 1.0, 4)  # samples at 0, 1/3, 2/3, 1: the hand hits the needle at 1/2
    q = spline.positions(torch.tensor(times))[0]
    sample_check = ObstacleProvider(arm, model, needle).signed_distances(q)
    assert float(sample_check.min()) > 0  # every sample clear: the sample check passes it
    regions = build_regions(arm, model, needle)
    cert = _certify(PiecewiseCubic.from_spline(spline), regions, arm, times)
    assert not cert.proven
    hit = [f for f in cert.findings if f.name == "hand_fixed_r1|needle"]
    assert len(hit) == 1 and hit[0].status == "violation"
    assert hit[0].interval == (1, 2) and 1 / 3 < hit[0].time < 2 / 3 and hit[0].distance <= 0
    assert {f.kind for f in cert.findings} == {"obstacle"}  # nothing else fails
    # the same curve without the needle is proven free, with a positive proven clearance
    free = _certify(PiecewiseCubic.from_spline(spline), build_regions(arm, model), arm, times)
    assert free.proven and free.clearance["self"] > 0 and free.midpoints > 0


def test_every_non_adjacent_pair_is_a_region(arm, model, free_regions):
    excluded = [p for p in model.excluded["right"] if p.reason != "adjacent"]
    names = set(free_regions.names)
    assert len(free_regions) == len(model.self_pairs("right")) + len(excluded)
    assert {f"{p.link_a}|{p.link_b}" for p in excluded} <= names
    roles = dict(zip(free_regions.names, free_regions.roles, strict=True))
    assert all(roles[f"{p.link_a}|{p.link_b}"] == p.reason for p in excluded)


def test_an_excluded_pair_brought_into_contact_is_reported(arm, model):
    """A kept pair re-labelled never_close (so the metric ignores it) at a configuration where
    its capsules touch: certification still checks it and names it."""
    provider = SelfCollisionProvider(arm, model)
    g = torch.Generator().manual_seed(0)
    q = arm.lower + (arm.upper - arm.lower) * torch.rand(4000, 8, generator=g, dtype=F64)
    d = provider.signed_distances(q)
    col = int(torch.nonzero((d <= -0.005).any(0)).flatten()[0])
    pair = provider.pairs[col]
    row = int(torch.argmin(d[:, col]))
    moved = replace(
        model,
        pairs={**model.pairs, "right": tuple(p for p in model.pairs["right"] if p != pair)},
        excluded={
            **model.excluded,
            "right": (*model.excluded["right"], ExcludedPair(pair.link_a, pair.link_b, "never_close")),
        },
    )
    assert pair not in SelfCollisionProvider(arm, moved).pairs  # out of the metric
    times = np.array([0.0, 1.0])
    curve = PiecewiseCubic.from_samples(times, q[[row, row]].numpy())
    cert = _certify(curve, build_regions(arm, moved), arm, times)
    name = f"{pair.link_a}|{pair.link_b}"
    assert not cert.proven
    assert any(f.name == name and f.role == "never_close" and f.status == "violation" for f in cert.findings)
    close = {e["name"]: e for e in cert.excluded_close}
    assert close[name]["role"] == "never_close" and close[name]["min_distance_m"] <= 0


def test_tunnelling_is_found_on_the_meshes_too(arm, model):
    spline, needle = _needle_scene(arm, model)
    times = np.linspace(0.0, 1.0, 4)
    regions = build_regions(arm, model, needle, geometry="mesh")
    cert = _certify(PiecewiseCubic.from_spline(spline), regions, arm, times)
    hit = [f for f in cert.findings if f.name == "hand_fixed_r1|needle"]
    assert not cert.proven and len(hit) == 1 and hit[0].interval == (1, 2) and hit[0].distance <= 0
    assert cert.mesh_evaluations > 0
    # the mesh distance at the reported time is inside, recomputed by the mesh checker
    from geodesic_transfer.collision.mesh_check import MeshCollisionChecker

    q = torch.tensor(PiecewiseCubic.from_spline(spline).positions([hit[0].time]))
    assert bool(MeshCollisionChecker(arm, model, needle, pairs=[]).check(q).obstacle_collision[0])
