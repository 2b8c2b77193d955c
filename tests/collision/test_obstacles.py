"""Obstacles in the world frame: configuration, world -> base conversion, distances, and
the mesh ground truth against the table."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from geodesic_transfer.collision.mesh_check import MeshCollisionChecker
from geodesic_transfer.collision.obstacles import (
    BoxObstacle,
    CapsuleObstacle,
    SphereObstacle,
    base_from_world,
    obstacles_from_config,
    table,
)
from geodesic_transfer.collision.primitives import (
    Box,
    Capsule,
    Sphere,
    capsule_box,
    capsule_capsule,
    capsule_sphere,
)
from geodesic_transfer.collision.providers import ObstacleProvider
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.errors import CollisionModelError
from geodesic_transfer.robot import load_robot

F64 = torch.float64
HAND_ABOVE_TABLE = [0.211, 1.004, 0.448, 1.479, 1.996, -0.258, -0.64, -1.52]
HAND_IN_TABLE = [0.276, 1.116, 0.032, 0.822, 1.396, -0.162, -0.118, -1.52]

CONFIG = [
    {"type": "box", "center": [0.7, 0.0, 0.8], "size": [0.3, 1.0, 0.04], "name": "table"},
    {"type": "sphere", "center": [0.5, -0.3, 1.2], "radius": 0.1},
    {"type": "capsule", "a": [0.6, -0.6, 0.9], "b": [0.6, 0.2, 1.3], "radius": 0.05},
    {"type": "box", "center": [0.4, -0.5, 1.0], "size": [0.1, 0.2, 0.3], "rpy": [0.1, 0.2, 0.3]},
]


@pytest.fixture(scope="module")
def right():
    return load_robot("armar6", "right")


@pytest.fixture(scope="module")
def model():
    return load_collision_model()


# --------------------------------------------------------------------------- config


def test_config_builds_obstacles():
    obs = obstacles_from_config(CONFIG)
    assert [type(o) for o in obs] == [BoxObstacle, SphereObstacle, CapsuleObstacle, BoxObstacle]
    assert obs[0].name == "table" and np.allclose(obs[0].size, [0.3, 1.0, 0.04])
    R = obs[3].rotation
    assert np.allclose(R.T @ R, np.eye(3)) and not np.allclose(R, np.eye(3))
    assert obstacles_from_config(None) == []
    assert obstacles_from_config([o.to_config() for o in obs[:3]])[2].radius == 0.05


@pytest.mark.parametrize(
    "entry, message",
    [
        (
            {"type": "box", "center": [0, 0, 0], "size": [1, 0, 1]},
            r"obstacles\[2\]\.size: must be 3 positive numbers \(m\), got \[1, 0, 1\]",
        ),
        ({"type": "box", "center": [0, 0, 0], "size": [1, -1, 1]}, r"obstacles\[2\]\.size: must be 3 positive numbers"),
        (
            {"type": "box", "center": [0, 0], "size": [1, 1, 1]},
            r"obstacles\[2\]\.center: must be 3 finite numbers, got \[0, 0\]",
        ),
        (
            {"type": "box", "center": [0, 0, 0], "size": [1, 1, 1, 1]},
            r"obstacles\[2\]\.size: must be 3 positive numbers",
        ),
        (
            {"type": "cone", "center": [0, 0, 0]},
            r"obstacles\[2\]\.type: unknown obstacle type 'cone'; valid types are box, sphere",
        ),
        ({"center": [0, 0, 0]}, r"obstacles\[2\]\.type: unknown obstacle type None"),
        (
            {"type": "sphere", "center": [0, 0, 0], "radius": 0},
            r"obstacles\[2\]\.radius: must be a positive number \(m\), got 0",
        ),
        ({"type": "sphere", "center": [0, 0, 0]}, r"obstacles\[2\]\.radius: is missing"),
        (
            {"type": "capsule", "a": [0, 0, 0], "b": [0, 0, "x"], "radius": 0.1},
            r"obstacles\[2\]\.b: must be 3 finite numbers",
        ),
        (
            {"type": "sphere", "center": [0, 0, 0], "radius": 0.1, "colour": "red"},
            r"obstacles\[2\]\.colour: unknown field for a sphere",
        ),
        (
            {"type": "box", "center": [0, 0, 0], "size": [1, 1, 1], "rpy": [0, 0]},
            r"obstacles\[2\]\.rpy: must be 3 finite numbers",
        ),
        (
            {"type": "box", "center": [0, 0, 0], "size": [1, 1, 1], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]},
            r"obstacles\[2\]\.rotation: must be a proper rotation matrix",
        ),
        ("table", r"obstacles\[2\]: must be a mapping"),
    ],
)
def test_config_errors_name_the_field(entry, message):
    with pytest.raises(CollisionModelError, match=message):
        obstacles_from_config(CONFIG[:2] + [entry])


def test_direct_construction_errors():
    with pytest.raises(CollisionModelError, match=r"BoxObstacle\.size: must be 3 positive numbers"):
        BoxObstacle([0, 0, 0], [0.1, 0.1, 0.0])
    with pytest.raises(CollisionModelError, match=r"SphereObstacle\.radius: must be a positive"):
        SphereObstacle([0, 0, 0], -1.0)
    with pytest.raises(CollisionModelError, match="must be a list of obstacle mappings"):
        obstacles_from_config({"type": "box"})


# --------------------------------------------------------------------------- frames


def test_world_to_base(right):
    T = base_from_world(right)  # the torso frame is the world turned by -pi/2 and lifted
    assert torch.allclose(T[:3, :3], torch.tensor([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]], dtype=F64), atol=1e-12)
    assert torch.allclose(T[:3, 3], torch.tensor([0.0, 0.0, -1.195], dtype=F64), atol=1e-12)
    box = table().primitive(T)
    assert torch.allclose(box.center, torch.tensor([0.0, 0.7, 0.8 - 1.195], dtype=F64), atol=1e-12)
    assert torch.allclose(box.half_size, torch.tensor([0.15, 0.5, 0.02], dtype=F64))
    lowered = load_robot("armar6", "right", torso_height=-0.2)
    assert math.isclose(float(base_from_world(lowered)[2, 3]), -0.995, abs_tol=1e-12)
    # the robot faces +x of the world: the hand of the stretched-out right arm is at -y
    q0 = torch.zeros(1, 8, dtype=F64)
    hand = torch.linalg.inv(T) @ right.link_pose(q0)[0]
    assert hand[1, 3] < -0.8


def test_distances_are_frame_invariant(right, model):
    """ObstacleProvider (base frame) against the primitives evaluated in the WORLD frame."""
    obs = obstacles_from_config(CONFIG)
    provider = ObstacleProvider(right, model, obs)
    assert provider.num_regions == 9 * len(obs)
    g = torch.Generator().manual_seed(7)
    q = right.lower + (right.upper - right.lower) * torch.rand(12, 8, generator=g, dtype=F64)
    q = torch.cat([q, torch.tensor([HAND_IN_TABLE], dtype=F64)])
    res = provider.distances(q)
    T_wb = torch.linalg.inv(base_from_world(right))
    T = T_wb @ right.link_transforms(q)
    eye = torch.eye(4, dtype=F64)
    regions = zip(provider.region_links, provider.region_obstacles, strict=True)
    for r, (link, o) in enumerate(regions):
        cap = model.body(link).in_frame(T[:, right.link_index(link)])
        ob = obs[o]
        prim = ob.primitive(eye)  # world frame
        fn = {Box: capsule_box, Sphere: capsule_sphere, Capsule: capsule_capsule}[type(prim)]
        ref = fn(cap, prim)
        name = provider.region_names[r]
        assert torch.allclose(res.distance[:, r], ref.distance, atol=1e-10, rtol=0), name
        normal_world = res.normal[:, r] @ T_wb[:3, :3].T
        assert torch.allclose(normal_world, ref.normal, atol=1e-8, rtol=0)
    assert (res.distance < 0).any() and (res.distance > 0).any()


def test_sign_at_table_poses(right, model):
    provider = ObstacleProvider(right, model, [table()])
    d_above = provider.distances(torch.tensor([HAND_ABOVE_TABLE], dtype=F64)).distance
    d_in = provider.distances(torch.tensor([HAND_IN_TABLE], dtype=F64)).distance
    assert d_above.min() > 0.05
    assert d_in.min() < -0.05


# --------------------------------------------------------------------------- mesh check


def test_mesh_check_table(right, model):
    checker = MeshCollisionChecker(right, model, obstacles=[table()])
    provider = ObstacleProvider(right, model, [table()])
    q = torch.tensor([HAND_ABOVE_TABLE, HAND_IN_TABLE], dtype=F64)
    caps = provider.distances(q).distance
    assert caps[0].min() > 0.02  # capsules clear of the table by > 2 cm
    res = checker.check(q)
    assert not res.obstacle_collision[0] and not res.collision[0]
    assert res.obstacle_min_distance[0] >= float(caps[0].min()) - 1e-9
    assert res.obstacle_collision[1] and res.collision[1]  # the hand mesh penetrates the table
    assert res.obstacle_min_distance[1] < 0  # mesh against a primitive: a penetration depth
    hand = [k for k, pair in enumerate(res.pairs) if pair == ("hand_fixed_r1", "table")]
    assert res.pair_collision[1, hand[0]]


def test_gradcheck_with_the_hand_inside_the_table(right, model):
    """The capsule axis inside the box takes the penetration-depth branch."""
    provider = ObstacleProvider(right, model, [table()])
    q = torch.tensor([HAND_IN_TABLE], dtype=F64, requires_grad=True)
    d = provider.distances(q).distance
    hand = provider.region_links.index("hand_fixed_r1")
    assert d[0, hand] < -model.body("hand_fixed_r1").radius  # the axis is inside the table
    for name in ("distance", "normal", "point_a"):
        assert torch.autograd.gradcheck(lambda x, n=name: getattr(provider.distances(x), n), (q,), eps=1e-6, atol=1e-5)


def test_obstacle_fields_accept_numpy_scalars():
    box = obstacles_from_config(
        [{"type": "box", "center": [np.float32(0.5), 0.0, 1.0], "size": [0.2, np.int64(1), 0.1]}]
    )
    sphere = obstacles_from_config([{"type": "sphere", "center": [0.5, 0.0, 1.0], "radius": np.float64(0.1)}])
    assert box[0].size.tolist() == pytest.approx([0.2, 1.0, 0.1]) and sphere[0].radius == 0.1
    with pytest.raises(CollisionModelError, match="must be 3 finite numbers"):
        obstacles_from_config([{"type": "box", "center": [True, 0.0, 1.0], "size": [0.2, 0.2, 0.2]}])


def test_obstacle_provider_refuses_a_model_of_another_robot():
    from geodesic_transfer.robot import load_robot

    panda = load_robot("panda")
    with pytest.raises(CollisionModelError, match="collision model is for robot 'armar6', the arm is panda"):
        ObstacleProvider(
            panda, load_collision_model(), obstacles=[{"type": "sphere", "center": [0.5, 0, 0.5], "radius": 0.1}]
        )
    # without a model, the arm's robot's own is looked for: the Panda has none
    with pytest.raises(CollisionModelError, match="panda_collision.json: collision model file does not exist"):
        ObstacleProvider(panda, obstacles=[{"type": "sphere", "center": [0.5, 0, 0.5], "radius": 0.1}])
