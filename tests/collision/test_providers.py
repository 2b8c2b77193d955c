"""Self-collision and obstacle distance providers of the ARMAR-6 collision model.

Hand-picked poses (joint values found by damped least-squares IK on the wrist and hand
positions, rounded to 1e-3 rad; hand = origin of hand_fixed_*, world frame: z up, the robot
faces +x, the right arm is on the -y side, the table top spans x 0.55..0.85 m, z 0.78..0.82 m).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from geodesic_transfer.collision.mesh_check import MeshCollisionChecker
from geodesic_transfer.collision.obstacles import base_from_world, table
from geodesic_transfer.collision.other_arm import other_arm_link_poses
from geodesic_transfer.collision.primitives import Box, Capsule, capsule_box, capsule_capsule
from geodesic_transfer.collision.providers import ObstacleProvider, SelfCollisionProvider
from geodesic_transfer.collision.robot_geometry import body_parts, load_collision_model
from geodesic_transfer.errors import CollisionModelError
from geodesic_transfer.metrics.task_space import relative_jacobians
from geodesic_transfer.robot import load_robot

F64 = torch.float64

# right arm; hand above / inside / under the table (wrist ~0.4 m in front of the torso)
HAND_ABOVE_TABLE = [0.211, 1.004, 0.448, 1.479, 1.996, -0.258, -0.64, -1.52]
HAND_IN_TABLE = [0.276, 1.116, 0.032, 0.822, 1.396, -0.162, -0.118, -1.52]
HAND_UNDER_TABLE = [0.626, 0.714, -0.19, 0.513, 0.807, 0.145, 0.473, -1.52]
# arm hanging down beside the platform (both arms: the left arm is r1 rotated by 180 deg)
ARMS_DOWN = [0.855, -0.163, -0.24, 0.988, 0.716, -0.229, -0.108, -0.762]
# right hand in front of the torso to the left; the left arm crossing at the same height
# (forearms intersect) or higher and further out (clear)
CROSS_RIGHT = [0.911, 0.826, 0.405, 1.473, 1.899, -0.618, -0.64, -0.937]
CROSS_LEFT_COLLIDING = [-0.564, -0.253, -0.159, 0.777, 1.657, 0.053, 0.012, -0.093]
CROSS_LEFT_CLEAR = [-1.027, -0.544, 0.516, 0.062, 2.159, -0.293, -0.388, -0.811]


def q_of(values) -> torch.Tensor:
    return torch.tensor(values, dtype=F64)[None]


@pytest.fixture(scope="module")
def model():
    return load_collision_model()


@pytest.fixture(scope="module")
def right():
    return load_robot("armar6", "right")


@pytest.fixture(scope="module")
def left():
    return load_robot("armar6", "left")


@pytest.fixture(scope="module")
def self_right(right, model):
    return SelfCollisionProvider(right, model)


@pytest.fixture(scope="module")
def table_right(right, model):
    return ObstacleProvider(right, model, [table()])


def random_q(arm, n, seed=0):
    g = torch.Generator().manual_seed(seed)
    return arm.lower + (arm.upper - arm.lower) * torch.rand(n, arm.dof, generator=g, dtype=F64)


def hand_world(arm, q) -> np.ndarray:
    T_wb = torch.linalg.inv(base_from_world(arm))
    x = arm.link_pose(q, arm.end_link)[0, :3, 3]
    return (T_wb[:3, :3] @ x + T_wb[:3, 3]).numpy()


# --------------------------------------------------------------------------- structure


def test_regions_and_kinds(self_right, table_right, model, right):
    assert self_right.kind == "self" and table_right.kind == "obstacle"
    n_parts = sum(len(body_parts(model.body(p.link_b))) for p in model.self_pairs("right"))
    assert self_right.num_regions == n_parts
    assert table_right.num_regions == 9  # t12 ... t8 and the hand against the table
    moving = set(right.moving_links())
    for r, p in enumerate(self_right.pairs):
        assert self_right.link_a[r] == right.link_index(p.link_a)
        expected = right.link_index(p.link_b) if p.link_b in moving else -1
        assert self_right.link_b[r] == expected
    assert (table_right.link_b == -1).all()
    res = self_right.distances(random_q(right, 3))
    assert res.distance.shape == (3, self_right.num_regions)
    shape = (3, self_right.num_regions, 3)
    assert res.normal.shape == res.point_a.shape == res.point_b.shape == shape
    assert torch.allclose(res.normal.norm(dim=-1), torch.ones(()).to(F64), atol=1e-12)


def test_model_robot_mismatch(model, right):
    import dataclasses

    other = dataclasses.replace(model, robot="panda")
    with pytest.raises(CollisionModelError, match="collision model is for robot 'panda'"):
        SelfCollisionProvider(right, other)
    no_left = dataclasses.replace(model, pairs={"right": model.pairs["right"]})
    with pytest.raises(CollisionModelError, match="no self-collision pairs for arm 'left'"):
        SelfCollisionProvider(load_robot("armar6", "left"), no_left)


# --------------------------------------------------------------------------- signs at poses


def test_zero_configuration_is_collision_free(self_right, table_right, right, left, model):
    q0 = torch.zeros(1, 8, dtype=F64)
    assert self_right.distances(q0).distance.min() > 0.01
    assert SelfCollisionProvider(left, model).distances(q0).distance.min() > 0.01
    assert table_right.distances(q0).distance.min() > 0.3


def test_arms_down(right, left, model):
    q = q_of(ARMS_DOWN)
    assert hand_world(right, q)[2] < 0.5 and hand_world(left, q)[2] < 0.5
    d_right = SelfCollisionProvider(right, model, other_arm_q=q[0]).distances(q).distance
    d_left = SelfCollisionProvider(left, model, other_arm_q=q[0]).distances(q).distance
    assert d_right.min() > 0.005 and d_left.min() > 0.005
    assert ObstacleProvider(right, model, [table()]).distances(q).distance.min() > 0.2


def _arm_arm(provider, side_suffix):
    return [
        r
        for r, p in enumerate(provider.pairs)
        if p.link_b.endswith(side_suffix) and p.link_b.startswith(("arm_t", "hand"))
    ]


def test_arms_crossed_in_front_of_the_torso(right, left, model):
    qr = q_of(CROSS_RIGHT)
    hr = hand_world(right, qr)
    assert hr[0] > 0.3 and hr[1] > 0.1  # right hand in front, on the left side
    for q_left, colliding in ((CROSS_LEFT_COLLIDING, True), (CROSS_LEFT_CLEAR, False)):
        ql = q_of(q_left)
        hl = hand_world(left, ql)
        assert hl[0] > 0.3 and hl[1] < -0.1  # left hand in front, on the right side
        sp_r = SelfCollisionProvider(right, model, other_arm_q=ql[0])
        sp_l = SelfCollisionProvider(left, model, other_arm_q=qr[0])
        d_r, d_l = sp_r.distances(qr).distance[0], sp_l.distances(ql).distance[0]
        arm_arm_r = d_r[_arm_arm(sp_r, "_r0")]
        arm_arm_l = d_l[_arm_arm(sp_l, "_r1")]
        # the same arm-arm pairs seen from either arm
        assert torch.allclose(arm_arm_r.min(), arm_arm_l.min(), atol=1e-12)
        if colliding:
            assert arm_arm_r.min() < -0.05
            assert d_r.min() == arm_arm_r.min()
        else:
            assert arm_arm_r.min() > 0.02 and d_r.min() > 0.02 and d_l.min() > 0.02


@pytest.mark.parametrize(
    "q, sign, hand_z",
    [(HAND_ABOVE_TABLE, +1, (0.95, 1.1)), (HAND_IN_TABLE, -1, (0.77, 0.83)), (HAND_UNDER_TABLE, +1, (0.55, 0.72))],
    ids=["above", "in", "under"],
)
def test_hand_and_table(q, sign, hand_z, right, self_right, table_right):
    q = q_of(q)
    h = hand_world(right, q)
    assert 0.55 < h[0] < 0.85 and hand_z[0] < h[2] < hand_z[1]  # over / in / under the top
    d = table_right.distances(q).distance[0]
    hand = table_right.region_links.index("hand_fixed_r1")
    if sign > 0:
        assert d.min() > 0.01
    else:
        assert d[hand] < -0.05
    assert self_right.distances(q).distance.min() > 0.005  # no self-collision meanwhile


# --------------------------------------------------------------------------- numerics


def test_batch_equals_loop(self_right, table_right, right):
    q = random_q(right, 6, seed=1)
    for provider in (self_right, table_right):
        batch = provider.distances(q)
        for i in range(len(q)):
            one = provider.distances(q[i : i + 1])
            for name in ("distance", "normal", "point_a", "point_b"):
                assert torch.allclose(getattr(batch, name)[i], getattr(one, name)[0], atol=1e-12, rtol=0), name


def _reference(provider, arm, model, q, other_poses=None):
    """Independent evaluation with the public primitives from link_transforms."""
    T = arm.link_transforms(q)
    moving = set(arm.moving_links())
    dist, pa, pb = [], [], []
    for r, p in enumerate(provider.pairs):
        cap = model.body(p.link_a).in_frame(T[:, arm.link_index(p.link_a)])
        if p.link_b in moving:
            other = model.body(p.link_b).in_frame(T[:, arm.link_index(p.link_b)])
        else:
            pose = T[0, arm.link_index(p.link_b)]
            if other_poses and p.link_b in other_poses:
                pose = other_poses[p.link_b]
            part = body_parts(model.body(p.link_b))[provider.region_parts[r] or 0]
            other = part.in_frame(pose)
        res = capsule_capsule(cap, other) if isinstance(other, Capsule) else capsule_box(cap, other)
        dist.append(res.distance)
        pa.append(res.point_a)
        pb.append(res.point_b)
    return torch.stack(dist, 1), torch.stack(pa, 1), torch.stack(pb, 1)


def test_lean_kernels_match_the_primitives_and_closest_points(self_right, right, model):
    q = torch.cat([random_q(right, 40, seed=2), q_of(HAND_IN_TABLE), torch.zeros(1, 8, dtype=F64)])
    res = self_right.distances(q)
    d_ref, pa_ref, pb_ref = _reference(self_right, right, model, q)
    assert (d_ref < 0).any() and (d_ref > 0).any()
    assert torch.allclose(res.distance, d_ref, atol=1e-10, rtol=0)
    # x_a(q) from point_positions(q, link_a, point_a) is the primitive's witness point
    x_a = right.point_positions(q, res.link_a, res.point_a)
    assert torch.allclose(x_a, pa_ref, atol=1e-9, rtol=0)
    moving_b = res.link_b >= 0
    x_b = right.point_positions(q, res.link_b.clamp(min=0), res.point_b)
    x_b = torch.where(moving_b[None, :, None], x_b, res.point_b)
    assert torch.allclose(x_b, pb_ref, atol=1e-9, rtol=0)
    assert torch.allclose(x_b, x_a + res.distance[..., None] * res.normal, atol=1e-9, rtol=0)


def test_obstacle_closest_points(table_right, right):
    q = torch.cat([random_q(right, 20, seed=3), q_of(HAND_IN_TABLE)])
    res = table_right.distances(q)
    tab = table().primitive(base_from_world(right))
    T = right.link_transforms(q)
    for r, link in enumerate(table_right.region_links):
        cap = table_right.model.body(link).in_frame(T[:, right.link_index(link)])
        ref = capsule_box(cap, Box(tab.center, tab.rotation, tab.half_size))
        assert torch.allclose(res.distance[:, r], ref.distance, atol=1e-10, rtol=0)
        x_a = right.point_positions(q, res.link_a[r : r + 1], res.point_a[:, r : r + 1])[:, 0]
        assert torch.allclose(x_a, ref.point_a, atol=1e-9, rtol=0)
        assert torch.allclose(res.point_b[:, r], ref.point_b, atol=1e-9, rtol=0)


def test_gradcheck(self_right, table_right, right):
    q = random_q(right, 2, seed=4).requires_grad_(True)
    for provider in (self_right, table_right):
        assert torch.autograd.gradcheck(lambda x, p=provider: p.distances(x).distance, (q,), eps=1e-6, atol=1e-5)
    assert torch.autograd.gradcheck(lambda x: table_right.distances(x).normal, (q,), eps=1e-6, atol=1e-5)


def test_distance_gradient_is_minus_relative_jacobian_times_normal(self_right, table_right, right):
    q = random_q(right, 1, seed=5)
    for provider in (self_right, table_right):
        res = provider.distances(q)
        J = relative_jacobians(right, q, res)[0]  # (R, 3, d)
        predicted = -torch.einsum("rxi,rx->ri", J, res.normal[0])

        def dist(x, p=provider):
            return p.distances(x).distance[0]

        auto = torch.autograd.functional.jacobian(dist, q)[:, 0]
        assert torch.allclose(auto, predicted, atol=1e-9, rtol=0)
        h = 1e-6
        fd = torch.stack([(dist(q + h * e) - dist(q - h * e)) / (2 * h) for e in torch.eye(8, dtype=F64)[:, None]], 1)
        assert torch.allclose(fd, predicted, atol=1e-6, rtol=0)


def test_other_arm_configuration(right, left, model):
    q_left = torch.tensor(CROSS_LEFT_COLLIDING, dtype=F64)
    default = SelfCollisionProvider(right, model)
    moved = SelfCollisionProvider(right, model, other_arm_q=q_left)
    qr = q_of(CROSS_RIGHT)
    d0, d1 = default.distances(qr).distance[0], moved.distances(qr).distance[0]
    arm_arm = _arm_arm(moved, "_r0")
    assert (d0[arm_arm] - d1[arm_arm]).abs().max() > 0.1
    others = [r for r in range(moved.num_regions) if r not in arm_arm]
    assert torch.allclose(d0[others], d1[others])
    poses = other_arm_link_poses(right, q_left)
    d_ref, _, _ = _reference(moved, right, model, qr, poses)
    assert torch.allclose(d1, d_ref[0], atol=1e-10)
    with pytest.raises(CollisionModelError, match="other_arm_q must be one configuration"):
        SelfCollisionProvider(right, model, other_arm_q=torch.zeros(2, 8, dtype=F64))


# --------------------------------------------------------------------------- mesh check


def test_mesh_check_self_collision(right, model):
    qr = q_of(CROSS_RIGHT)
    q_clear = torch.tensor(CROSS_LEFT_CLEAR, dtype=F64)
    clear = MeshCollisionChecker(right, model, other_arm_q=q_clear)
    d_caps = SelfCollisionProvider(right, model, other_arm_q=q_clear).distances(qr).distance
    assert d_caps.min() > 0.02  # capsules separated by > 2 cm ...
    res = clear.check(qr)
    assert not res.self_collision[0]  # ... so the meshes are separated too
    assert res.self_min_distance[0] >= float(d_caps.min()) - 1e-9
    q_hit = torch.tensor(CROSS_LEFT_COLLIDING, dtype=F64)
    hit = MeshCollisionChecker(right, model, other_arm_q=q_hit)
    res = hit.check(qr)
    assert res.self_collision[0] and res.collision[0]
    names = [f"{a}|{b}" for a, b in hit.pairs]
    assert any(res.pair_collision[0, k] and "_r0" in names[k] for k in range(len(names)))


def test_signed_distances_equal_the_full_query(right, model):
    """The distance-only query (one kernel call per pair group) gives the full query's
    distances (the moving and the static capsule pairs in one call) bit for bit."""
    q = random_q(right, 50, seed=4)
    for provider in (SelfCollisionProvider(right, model), ObstacleProvider(right, model, obstacles=[table()])):
        assert torch.equal(provider.signed_distances(q), provider.distances(q).distance)


def test_one_kernel_call_for_both_capsule_groups_keeps_values_and_gradients(right, model):
    """With gradients, the moving and the static capsule pairs are evaluated in one kernel
    call: each region's witnesses and their gradients equal those of an evaluator holding that
    group's regions alone, bit for bit (the inputs are concatenated group by group)."""
    from geodesic_transfer.collision.pair_evaluator import PairEvaluator

    provider = SelfCollisionProvider(right, model)
    evaluator = provider._eval
    assert evaluator.counts["moving"] and evaluator.counts["capsule"]
    columns = {"moving": [], "capsule": []}
    for column, r in enumerate(evaluator.order):
        kind = provider._regions[r][1][0]
        if kind in columns:
            columns[kind].append(column)
    q = random_q(right, 7, seed=8).requires_grad_(True)
    g = torch.Generator().manual_seed(9)
    both = evaluator.evaluate(right.joint_frames(q), link_frames=False)
    for cols in columns.values():
        alone = PairEvaluator(provider.capsules, [provider._regions[evaluator.order[c]] for c in cols])
        single = alone.evaluate(right.joint_frames(q), link_frames=False)
        index = torch.tensor(cols)
        for merged, own in zip(both, single, strict=True):
            part = merged.index_select(1, index)
            assert torch.equal(part, own)
            weights = torch.randn(own.shape, generator=g, dtype=F64)
            (grad_merged,) = torch.autograd.grad((part * weights).sum(), q, retain_graph=True)
            (grad_own,) = torch.autograd.grad((own * weights).sum(), q, retain_graph=True)
            assert torch.equal(grad_merged, grad_own)


def test_distances_of_one_region_each_equal_the_full_query(right, model):
    """distances_of(q, regions): region regions[m] at q[m], evaluated alone (the guard's
    suspects), the value of the full query to rounding (the forward kinematics of fewer
    configurations can round differently), also where that is shared with another provider
    inside one kinematics block."""
    from geodesic_transfer.collision.providers import share_evaluation
    from geodesic_transfer.robot.kinematics_cache import shared_kinematics

    q = random_q(right, 40, seed=5)
    g = torch.Generator().manual_seed(6)
    self_p, table_p = SelfCollisionProvider(right, model), ObstacleProvider(right, model, obstacles=[table()])
    share_evaluation(self_p, table_p)
    for provider in (self_p, table_p):
        regions = torch.randint(0, provider.num_regions, (len(q),), generator=g)
        regions[:3] = regions[0]  # a region asked for at several configurations
        full = provider.signed_distances(q)
        with shared_kinematics():
            shared = provider.signed_distances(q)
        alone = provider.distances_of(q, regions)
        for reference in (full, shared):
            torch.testing.assert_close(alone, reference.gather(1, regions[:, None])[:, 0], rtol=0, atol=1e-15)
        with pytest.raises(CollisionModelError, match="out of range"):
            provider.distances_of(q[:1], torch.tensor([provider.num_regions]))


def test_shared_evaluation_gives_the_same_witnesses_and_gradients(right, model):
    """Self collision and a table evaluated in one kernel pass: same values and gradients
    as each provider alone; the result is reused only for the same frames object."""
    from geodesic_transfer.collision.providers import share_evaluation

    alone = (SelfCollisionProvider(right, model), ObstacleProvider(right, model, obstacles=[table()]))
    together = (SelfCollisionProvider(right, model), ObstacleProvider(right, model, obstacles=[table()]))
    shared = share_evaluation(*together)
    q = random_q(right, 12, seed=3).requires_grad_(True)
    frames = right.joint_frames(q)
    for a, b in zip(alone, together, strict=True):
        ra, rb = a.witnesses(q, frames), b.witnesses(q, frames)
        for field in ("distance", "normal", "position_a", "position_b"):
            assert torch.equal(getattr(ra, field), getattr(rb, field)), field
        ga = torch.autograd.grad((ra.distance * ra.position_a.sum(-1)).sum(), q, retain_graph=True)[0]
        gb = torch.autograd.grad((rb.distance * rb.position_a.sum(-1)).sum(), q, retain_graph=True)[0]
        assert torch.allclose(ga, gb, rtol=1e-12, atol=1e-12)
    first = shared.evaluate(frames)
    assert shared.evaluate(frames) is first  # memo for the same frames
    assert shared.evaluate(right.joint_frames(q)) is not first  # new frames, new pass
    from geodesic_transfer.robot.kinematics_cache import shared_kinematics

    with shared_kinematics():
        inside = shared.evaluate(right.joint_frames(q))
        assert shared.evaluate(right.joint_frames(q)) is inside  # one FK pass, one kernel pass
    assert shared._last is None  # no graph outlives the block
    alone_self = SelfCollisionProvider(right, model)
    share_evaluation(alone_self, None)  # nothing to share with
    assert alone_self._shared is None


def test_shared_signed_distances_inside_a_block_are_one_pass_with_equal_values(right, model):
    """Inside shared_kinematics, the distance checks of providers that share an evaluation
    (what the line-search guard and the dense check run) pose the capsules and run each
    kernel once for all their regions; the values equal each provider alone, bit for bit.
    Outside a block each provider evaluates its own regions only."""
    from geodesic_transfer.collision.providers import share_evaluation
    from geodesic_transfer.robot.kinematics_cache import shared_kinematics

    alone = (SelfCollisionProvider(right, model), ObstacleProvider(right, model, obstacles=[table()]))
    together = (SelfCollisionProvider(right, model), ObstacleProvider(right, model, obstacles=[table()]))
    shared = share_evaluation(*together)
    calls = []
    evaluate = shared._eval.evaluate
    shared._eval.evaluate = lambda *a, **k: calls.append(1) or evaluate(*a, **k)
    q = random_q(right, 20, seed=5)
    with shared_kinematics():
        inside = [p.signed_distances(q) for p in together]
    assert len(calls) == 1  # one pass for both providers
    for a, b in zip(alone, inside, strict=True):
        assert torch.equal(a.signed_distances(q), b)
    assert shared._last_distances is None  # dropped with the block
    outside = [p.signed_distances(q) for p in together]
    assert len(calls) == 1  # outside a block: the providers' own evaluators
    assert all(torch.equal(a, b) for a, b in zip(outside, inside, strict=True))


def test_a_tilted_box_does_not_change_the_axis_aligned_boxes_evaluated_with_it(right, model):
    """Axis-aligned and other boxes are separate kernel groups: sharing one evaluation with a
    rotated table leaves the robot's own (axis-aligned) box regions bit for bit as alone
    (one tilted box used to send every box of the group down the general rotation path)."""
    from scipy.spatial.transform import Rotation

    from geodesic_transfer.collision.obstacles import BoxObstacle
    from geodesic_transfer.collision.providers import share_evaluation
    from geodesic_transfer.robot.kinematics_cache import shared_kinematics

    tilted = BoxObstacle((0.7, 0.0, 0.8), (0.3, 1.0, 0.04), rotation=Rotation.from_euler("z", 0.3).as_matrix())
    alone = (SelfCollisionProvider(right, model), ObstacleProvider(right, model, obstacles=[table(), tilted]))
    together = (SelfCollisionProvider(right, model), ObstacleProvider(right, model, obstacles=[table(), tilted]))
    shared = share_evaluation(*together)
    assert shared._eval.counts["box"] > 0 and shared._eval.counts["tilted_box"] > 0
    q = random_q(right, 200, seed=6)
    with shared_kinematics():
        inside = [p.signed_distances(q) for p in together]
    for a, b in zip(alone, inside, strict=True):
        assert torch.equal(a.signed_distances(q), b)


@pytest.mark.parametrize("form", ["rank_one", "isotropic", "pullback"])
@pytest.mark.parametrize("shared", [True, False])
def test_summed_region_terms_equal_the_term_by_term_sum(right, model, form, shared):
    """Self-collision and obstacle terms with one barrier are evaluated as one region set
    (the providers' regions concatenated, with or without one shared kernel pass): G and its
    gradient equal the sum of the terms evaluated one by one."""
    from geodesic_transfer.collision.providers import share_evaluation
    from geodesic_transfer.metrics import KineticEnergyMetric, TaskSpaceRegionMetric, make_barrier
    from geodesic_transfer.metrics.base import SumMetric

    providers = (SelfCollisionProvider(right, model), ObstacleProvider(right, model, obstacles=[table()]))
    if shared:
        share_evaluation(*providers)
    barrier = make_barrier("inv", sigma=1.0)
    terms = [TaskSpaceRegionMetric(right, p, barrier, form=form) for p in providers]
    metric = KineticEnergyMetric(right) + terms[0] + terms[1]
    assert [len(g) for g in metric.groups()] == [1, 2]  # the two region terms are one group
    q = random_q(right, 6, seed=8).requires_grad_(True)
    G = metric.metric_tensor(q)
    reference = sum(t.metric_tensor(q) for t in metric.terms)
    scale = reference.detach().abs().max()
    assert torch.allclose(G, reference, rtol=0, atol=1e-12 * scale)
    v = torch.randn(6, right.dof, generator=torch.Generator().manual_seed(1), dtype=F64)
    g = torch.autograd.grad(torch.einsum("bi,bij,bj->", v, G, v), q)[0]
    g_ref = torch.autograd.grad(torch.einsum("bi,bij,bj->", v, reference, v), q)[0]
    assert torch.allclose(g, g_ref, rtol=0, atol=1e-10 * g_ref.abs().max())
    # a different barrier (or form, damping, arm) is not summed with them
    other = TaskSpaceRegionMetric(right, providers[1], make_barrier("inv", sigma=2.0), form=form)
    assert [len(g) for g in SumMetric([terms[0], other]).groups()] == [1, 1]


def test_two_arm_distances_equal_the_self_provider_with_the_other_arm_posed(right, left, model):
    """Both arms moving: at each instant the distances equal those of the right arm's
    self-collision provider with the left arm held at that instant's configuration."""
    from geodesic_transfer.collision.pair_evaluator import two_arm_distances

    q_r, q_l = random_q(right, 4, seed=5), random_q(left, 4, seed=6)
    d, names = two_arm_distances(right, q_r, left, q_l, model)
    assert d.shape == (4, len(names)) and len(names) > 50
    for t in range(4):
        provider = SelfCollisionProvider(right, model, other_arm_q=q_l[t])
        ref = provider.signed_distances(q_r[t : t + 1])[0]
        index = {name: i for i, name in enumerate(provider.region_names)}
        assert all(n in index for n in names)
        expected = torch.stack([ref[index[n]] for n in names])
        assert torch.allclose(d[t], expected, atol=1e-12)
    with pytest.raises(CollisionModelError, match="same instants"):
        two_arm_distances(right, q_r, left, q_l[:2], model)
