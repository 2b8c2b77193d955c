"""The fitted ARMAR-6 collision model (the shipped armar6_collision.json) and its loader.

The 20000-sample pair derivation runs in scripts/fit_capsules.py; these tests read the
committed file and check it against the meshes and the kinematic tree.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from geodesic_transfer.collision.robot_geometry import (
    EXCLUSION_REASONS,
    CompoundShape,
    body_parts,
    default_model_path,
    load_collision_model,
)
from geodesic_transfer.collision_fitting.fitting import (
    fit_box,
    fit_capsule,
    fit_split_boxes,
    load_link_mesh,
)
from geodesic_transfer.collision_fitting.pairs import are_adjacent, candidate_pairs
from geodesic_transfer.errors import CollisionModelError
from geodesic_transfer.resources import DATA_DIR
from geodesic_transfer.robot import load_robot

TOL = 1e-6  # m


@pytest.fixture(scope="module")
def arms():
    return {"right": load_robot("armar6", "right"), "left": load_robot("armar6", "left")}


@pytest.fixture(scope="module")
def model(arms):
    return load_collision_model(links=arms["right"].link_names)


@pytest.fixture(scope="module")
def raw():
    return json.loads(default_model_path().read_text())


# --------------------------------------------------------------------------- geometry


def test_default_path_is_the_repository_data_file():
    path = default_model_path()
    assert path == DATA_DIR / "armar6_collision.json" and path.is_file()
    assert path.is_file()


def test_every_link_with_collision_geometry_has_a_body(model, arms):
    urdf = arms["right"].urdf
    with_geometry = {n for n, link in urdf.links.items() if link.collisions}
    assert set(model.bodies) == with_geometry
    assert len(model.bodies) == 25
    moving = set(arms["right"].moving_links()) | set(arms["left"].moving_links())
    for name, body in model.bodies.items():
        if name in moving:  # the robot side of every pair is a capsule
            assert body.kind == "capsule", name
    assert model.bodies["platform"].kind == "compound"
    assert model.bodies["torso"].kind == "box"
    assert model.provenance["armar_version"] == "1.1.0"


def test_every_mesh_vertex_lies_inside_its_link_body(model, arms):
    urdf = arms["right"].urdf
    for name, body in model.bodies.items():
        mesh = load_link_mesh(urdf, name)
        assert len(mesh.vertices) >= 24
        outside = body.outside_distance(mesh.vertices)
        assert outside.max() <= TOL, (name, float(outside.max()))
        # the clipped edges (points along the triangles' edges) are inside too
        pts = mesh.edges[:, 0] + 0.37 * (mesh.edges[:, 1] - mesh.edges[:, 0])
        assert body.outside_distance(pts).max() <= TOL, name


def test_volume_ratios_are_recorded_and_plausible(model):
    for name, body in model.bodies.items():
        fit = body.fit
        ratio = fit["volume_ratio_vs_hull"]
        assert math.isclose(ratio, body.volume / fit["hull_volume_m3"], rel_tol=1e-9), name
        assert 1.0 <= ratio < 3.6, (name, ratio)
        assert fit["mesh_files"], name
    # identical meshes of both arms give identical fits (one seed for all links)
    for joint in ("t12", "t23", "t34", "t45", "t56", "t67", "t78", "t8"):
        r0, r1 = model.bodies[f"arm_{joint}_r0"], model.bodies[f"arm_{joint}_r1"]
        assert np.allclose(r0.a, r1.a) and np.allclose(r0.b, r1.b)
        assert r0.radius == r1.radius


def test_compound_platform_parts_are_boxes(model):
    platform = model.bodies["platform"]
    assert isinstance(platform, CompoundShape)
    assert len(body_parts(platform)) == 2
    assert all(p.kind == "box" for p in platform.parts)


def test_capsule_fit_recovers_a_capsule_and_is_reproducible():
    rng = np.random.default_rng(3)
    a, b, r = np.array([0.1, -0.2, 0.0]), np.array([0.3, 0.1, 0.25]), 0.07
    t = rng.uniform(0, 1, 120)
    u = rng.normal(size=(120, 3))
    axis = (b - a) / np.linalg.norm(b - a)
    u -= (u @ axis)[:, None] * axis
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    pts = a + t[:, None] * (b - a) + r * u
    ends = rng.normal(size=(80, 3))
    ends /= np.linalg.norm(ends, axis=1, keepdims=True)
    pts = np.vstack([pts, a + r * ends[:40], b + r * ends[40:]])
    fit1, fit2 = fit_capsule(pts, seed=0, restarts=1), fit_capsule(pts, seed=0, restarts=1)
    assert np.array_equal(fit1.a, fit2.a) and fit1.radius == fit2.radius
    true_volume = math.pi * r**2 * np.linalg.norm(b - a) + 4 / 3 * math.pi * r**3
    assert fit1.volume <= true_volume * 1.01
    assert fit1.radius >= r - 1e-3
    seg = fit1.b - fit1.a
    t = np.clip((pts - fit1.a) @ seg / (seg @ seg), 0, 1)
    assert np.linalg.norm(pts - fit1.a - t[:, None] * seg, axis=1).max() <= fit1.radius


def test_box_fits_enclose_points():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 1, (300, 3)) * [0.3, 0.1, 0.2]
    box = fit_box(pts)
    local = (pts - box.center) @ box.rotation
    assert (np.abs(local) <= box.half_size + 1e-12).all()
    assert box.volume <= 8 * 0.3 * 0.1 * 0.2 * 1.001
    # an L-shaped set of edges splits into two boxes of less total volume
    base = np.array([[[0, 0, 0], [1, 0, 0]], [[0, 1, 0], [1, 1, 0]], [[0, 0, 0.2], [1, 1, 0.2]]])
    post = np.array([[[0.4, 0.4, 0.2], [0.6, 0.6, 1.0]], [[0.4, 0.6, 0.2], [0.6, 0.4, 1.0]]])
    edges = np.concatenate([base, post]).astype(float)
    boxes = fit_split_boxes(edges, max_boxes=3)
    assert 2 <= len(boxes) <= 3
    assert sum(b.volume for b in boxes) < 0.5 * 1.0  # the single box is 1 m^3
    t = np.linspace(0, 1, 101)[:, None, None]
    pts = (edges[None, :, 0] + t * (edges[None, :, 1] - edges[None, :, 0])).reshape(-1, 3)
    outside = np.min([(np.abs(pts - b.center) - b.half_size).max(1) for b in boxes], axis=0)
    assert outside.max() <= 1e-12  # every point of every edge is in some box
    # a split gain nearer 1 accepts smaller steps: more boxes, never more volume, still enclosing
    finer = fit_split_boxes(edges, max_boxes=8, gain=0.99)
    assert len(finer) >= len(boxes) and sum(b.volume for b in finer) <= sum(b.volume for b in boxes) + 1e-12
    outside = np.min([(np.abs(pts - b.center) - b.half_size).max(1) for b in finer], axis=0)
    assert outside.max() <= 1e-12
    assert len(fit_split_boxes(edges, max_boxes=1)) == 1


# --------------------------------------------------------------------------- pair set


def test_pair_set_record(model, raw, arms):
    sc = raw["self_collision"]
    assert sc["samples"] == 20000 and sc["seed"] == 0 and sc["margin_m"] == 0.05
    for side, arm in arms.items():
        kept, excluded = model.pairs[side], model.excluded[side]
        moving = set(arm.moving_links())
        candidates = candidate_pairs(arm, list(model.bodies))
        assert len(candidates) == sc["candidates"][side] == len(kept) + len(excluded)
        assert {(p.link_a, p.link_b) for p in kept} | {(p.link_a, p.link_b) for p in excluded} == set(candidates)
        for p in kept:
            assert p.link_a in moving
            assert not are_adjacent(arm.urdf, p.link_a, p.link_b)
            assert p.stats["min_distance_m"] <= sc["margin_m"] and p.stats["max_distance_m"] > 0
        for p in excluded:
            assert p.reason in EXCLUSION_REASONS
            if p.reason == "always_touching":
                assert p.stats["max_distance_m"] <= 0
            if p.reason == "never_close":
                assert p.stats["min_distance_m"] > sc["margin_m"]
            if p.reason == "mesh_never_close":
                assert p.stats["mesh_min_distance_m"] > sc["mesh_margin_m"]
        reasons = {p.reason for p in excluded}
        assert {"adjacent", "always_touching", "never_close"} <= reasons
        # the pair set covers the arm itself, torso, head, platform and the other arm
        others = {p.link_b for p in kept}
        other_side = "r0" if side == "right" else "r1"
        assert {"torso", "upper_neck", "platform"} <= others
        assert any(n.endswith(other_side) for n in others)
        assert any(n in moving for n in others)


def test_adjacency_across_fixed_joints(arms):
    urdf = arms["right"].urdf
    assert are_adjacent(urdf, "hand_fixed_r1", "arm_t8_r1")  # rigidly attached
    assert are_adjacent(urdf, "hand_fixed_r1", "arm_t78_r1")  # one joint (t8)
    assert are_adjacent(urdf, "arm_t12_r1", "torso")  # t12 joint, across the clavicle
    assert not are_adjacent(urdf, "arm_t34_r1", "arm_t12_r1")  # two joints
    assert not are_adjacent(urdf, "arm_t12_r1", "upper_neck")  # siblings on the torso


def test_hand_forearm_pair_is_excluded_by_the_meshes(model):
    excluded = {(p.link_a, p.link_b): p for p in model.excluded["right"]}
    pair = excluded[("hand_fixed_r1", "arm_t67_r1")]
    assert pair.reason == "mesh_never_close"
    assert pair.stats["touching_fraction"] > 0.1  # the capsules overlap often
    assert pair.stats["mesh_min_distance_m"] > 0.04  # the meshes never come close


# --------------------------------------------------------------------------- loader errors


def _write(tmp_path, data) -> Path:
    path = tmp_path / "model.json"
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return path


def test_missing_file(tmp_path):
    with pytest.raises(CollisionModelError, match="does not exist.*fit-collision"):
        load_collision_model(tmp_path / "nope.json")


def test_malformed_json(tmp_path):
    path = _write(tmp_path, '{"format": "geodesic_transfer.collision_model", ')
    with pytest.raises(CollisionModelError, match="malformed JSON at line 1"):
        load_collision_model(path)


def test_unknown_link(tmp_path, raw, arms):
    data = json.loads(json.dumps(raw))
    data["bodies"]["arm_t99_r1"] = data["bodies"]["arm_t12_r1"]
    with pytest.raises(CollisionModelError, match=r"bodies\.arm_t99_r1: unknown link 'arm_t99_r1'"):
        load_collision_model(_write(tmp_path, data), links=arms["right"].link_names)


def test_unknown_link_in_pair(tmp_path, raw, arms):
    data = json.loads(json.dumps(raw))
    data["self_collision"]["arms"]["right"]["kept"][0]["link_b"] = "elbow"
    message = r"self_collision\.arms\.right\.kept\[0\]\.link_b: unknown link 'elbow'"
    with pytest.raises(CollisionModelError, match=message):
        load_collision_model(_write(tmp_path, data), links=arms["right"].link_names)


@pytest.mark.parametrize("radius", [0.0, -0.05, "big", None])
def test_non_positive_radius(tmp_path, raw, arms, radius):
    data = json.loads(json.dumps(raw))
    data["bodies"]["hand_fixed_r1"]["radius"] = radius
    with pytest.raises(CollisionModelError, match=r"bodies\.hand_fixed_r1\.radius: must be a positive number"):
        load_collision_model(_write(tmp_path, data), links=arms["right"].link_names)


def test_other_field_errors(tmp_path, raw, arms):
    links = arms["right"].link_names
    cases = [
        (("bodies", "torso", "half_size"), [0.1, 0.0, 0.2], r"bodies\.torso\.half_size\[1\]: must be a positive"),
        (
            ("bodies", "torso", "rotation"),
            [[1, 0, 0], [0, 1, 0], [0, 0, -1]],
            r"bodies\.torso\.rotation: must be a proper rotation",
        ),
        (("bodies", "arm_t12_r1", "a"), [0.0, 0.1], r"bodies\.arm_t12_r1\.a: must be a list of 3 finite numbers"),
        (("bodies", "arm_t12_r1", "type"), "cone", r"bodies\.arm_t12_r1\.type: must be 'capsule', 'box' or 'compound'"),
        (("format",), "other", r"format: must be 'geodesic_transfer\.collision_model'"),
    ]
    for keys, value, message in cases:
        data = json.loads(json.dumps(raw))
        node = data
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value
        with pytest.raises(CollisionModelError, match=message):
            load_collision_model(_write(tmp_path, data), links=links)
    data = json.loads(json.dumps(raw))
    data["self_collision"]["arms"]["right"]["excluded"][0]["reason"] = "too_far"
    with pytest.raises(CollisionModelError, match=r"excluded\[0\]\.reason: must be one of"):
        load_collision_model(_write(tmp_path, data), links=links)
    data = json.loads(json.dumps(raw))
    del data["bodies"]["arm_t12_r1"]["radius"]
    with pytest.raises(CollisionModelError, match=r"bodies\.arm_t12_r1\.radius: is missing"):
        load_collision_model(_write(tmp_path, data), links=links)


def test_round_trip(tmp_path, model, arms):
    from geodesic_transfer.collision.robot_geometry import save_collision_model

    path = save_collision_model(model, tmp_path / "copy.json")
    again = load_collision_model(path, links=arms["right"].link_names)
    assert {k: b.to_json() for k, b in again.bodies.items()} == {k: b.to_json() for k, b in model.bodies.items()}
    assert again.pairs == model.pairs
    assert [p.reason for p in again.excluded["left"]] == [p.reason for p in model.excluded["left"]]
