"""The Unitree G1's collision model (the shipped g1_collision.json, `geodesic-transfer
fit-collision g1`): its capsules and boxes enclose the URDF's collision geometry, its distances
never exceed coal's on the meshes, and its pair sets follow the kinematic tree.

``scripts/check_collision_model.py g1 --poses 1000`` runs the distance check on more poses.
"""

from __future__ import annotations

import numpy as np
import pytest

from geodesic_transfer.collision.link_meshes import link_mesh_triangles
from geodesic_transfer.collision.mesh_check import MeshPairChecker
from geodesic_transfer.collision.robot_geometry import default_model_path, load_collision_model
from geodesic_transfer.collision_fitting.pairs import (
    are_adjacent,
    link_poses,
    pair_distance_matrix,
    sample_configurations,
)
from geodesic_transfer.robot import load_robot
from geodesic_transfer.robot.registry import ROBOTS

TOL = 1e-6  # m


@pytest.fixture(scope="module")
def arms():
    return {side: load_robot("g1", side) for side in ("right", "left")}


@pytest.fixture(scope="module")
def model(arms):
    return load_collision_model(robot="g1", links=arms["right"].link_names)


def test_the_entry_names_the_shipped_model(model):
    assert ROBOTS["g1"].collision_path() == default_model_path("g1") and default_model_path("g1").is_file()
    assert model.robot == "g1" and set(model.pairs) == {"right", "left"}


def test_every_vertex_of_the_collision_geometry_lies_inside_its_body(arms, model):
    """Every vertex of every collision element (meshes; spheres and cylinders tessellated on
    their surfaces; the rubber hands' visual meshes) is inside its link's body: the fraction
    outside is 0 for every link."""
    urdf = arms["right"].urdf
    outside = {}
    for link, body in model.bodies.items():
        vertices = np.concatenate([v for v, _ in link_mesh_triangles(urdf, link)])
        outside[link] = float((body.outside_distance(vertices) > TOL).mean())
    assert max(outside.values()) == 0.0, {k: v for k, v in outside.items() if v}
    assert {"left_rubber_hand", "right_rubber_hand"} <= set(model.bodies)


def test_primitives_are_taken_as_they_are(arms, model):
    urdf = arms["right"].urdf
    cylinder_links = [n for n, link in urdf.links.items() if link.collisions and link.collisions[0].kind == "cylinder"]
    assert cylinder_links  # the shoulder pitch and roll links
    for link in cylinder_links:
        geom = urdf.links[link].collisions[0]
        body = model.body(link)
        assert body.kind == "capsule"
        assert body.radius == pytest.approx(geom.size[0], abs=TOL)
        assert np.linalg.norm(body.b - body.a) == pytest.approx(geom.size[1], abs=TOL)


@pytest.mark.slow
def test_capsule_distances_are_conservative_against_the_meshes(arms, model):
    """At 100 random configurations of both arms, no kept pair's model distance exceeds the
    coal distance of the original geometry (the model encloses it)."""
    samples = sample_configurations(arms, 100, seed=7)
    checker = MeshPairChecker(arms["right"].urdf)
    for side in arms:
        pairs = [(p.link_a, p.link_b) for p in model.self_pairs(side)]
        capsule = pair_distance_matrix(arms, model, pairs, samples).numpy()
        for k, pair in enumerate(pairs):
            poses = link_poses(arms, pair, samples, slice(None))
            hit, mesh = checker.check(*pair, poses[pair[0]].numpy(), poses[pair[1]].numpy())
            mesh = np.where(hit, 0.0, mesh)
            assert (capsule[:, k] <= mesh + TOL).all(), (side, pair, float((capsule[:, k] - mesh).max()))


def test_pair_sets_follow_the_tree(arms, model):
    for side, arm in arms.items():
        moving = set(arm.moving_links())
        for p in model.self_pairs(side):
            assert p.link_a in moving
            assert not are_adjacent(arm.urdf, p.link_a, p.link_b)
        reasons = {p.reason for p in model.excluded[side]}
        assert "adjacent" in reasons and "never_close" in reasons
        # the other arm's hand is a kept pair of this arm's hand: the arms can cross
        other = "left" if side == "right" else "right"
        kept = {frozenset((p.link_a, p.link_b)) for p in model.self_pairs(side)}
        assert frozenset((f"{side}_rubber_hand", f"{other}_rubber_hand")) in kept
