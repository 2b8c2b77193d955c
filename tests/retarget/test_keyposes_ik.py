"""Key-pose mapping (MMM shoulder frame -> ARMAR-6 torso frame) and key-pose IK."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
import torch

from geodesic_transfer.errors import MotionError, RetargetingError, SegmentationError
from geodesic_transfer.human import mmm_arm
from geodesic_transfer.motion import Motion, load_motion
from geodesic_transfer.pipeline.keys import retarget_motion
from geodesic_transfer.retarget import (
    IKSettings,
    ReachabilityWarning,
    map_key_poses,
    neutral_configuration,
    robot_body_axes,
    solve_ik,
    solve_key_configurations,
)
from geodesic_transfer.robot import load_robot

MOTIONS = {
    "take_book": ("take_book_from_shelf_right_arm_01", "right"),
    "wave_left": ("wave_left01", "left"),
}
R_SUFFIX = {"right": "r1", "left": "r0"}
MARGIN = IKSettings().joint_margin


@pytest.fixture(scope="module")
def robots():
    return {side: load_robot("armar6", side) for side in ("right", "left")}


@pytest.fixture(scope="module")
def transfers(shared_data, robots):
    """Per motion: the pipeline with the default mapping (anchor: the shoulder joint arm_t23,
    s ~ 1.5) and the same boundaries mapped from the clavicle-like joint arm_t12 (s ~ 2)."""
    out = {}
    for key, (name, side) in MOTIONS.items():
        motion = load_motion(shared_data / "kit" / f"{name}.xml")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            retargeted = retarget_motion(motion, side, robots[side], tolerance=0.2)
            seg, kp23, rk23 = retargeted.segmentation, retargeted.key_poses, retargeted.keys.ik
            kp = map_key_poses(
                motion, side, robots[side], seg.boundaries, robot_shoulder_link=f"arm_t12_{R_SUFFIX[side]}"
            )
            rk = solve_key_configurations(robots[side], kp)
        out[key] = dict(
            motion=motion,
            side=side,
            seg=seg,
            kp=kp,
            rk=rk,
            kp23=kp23,
            rk23=rk23,
            warnings=[w for w in caught if issubclass(w.category, ReachabilityWarning)],
        )
        for label, k, r in (("arm_t12", kp, rk), ("arm_t23", kp23, rk23)):
            res = r.residuals_m[r.reachable] * 1e3
            print(
                f"{key}: {seg.num_segments} segments, anchor {label} (scale {k.scale:.3f}): "
                f"{r.num_unreachable}/{len(r.frames)} key poses unreachable, reachable "
                f"residuals max {float(res.max()):.4f} mm; all residuals (mm) "
                f"{np.round(r.residuals_m.numpy() * 1e3, 1).tolist()}"
            )
    return out


# ------------------------------------------------------------------------------------- IK
@pytest.mark.realdata
@pytest.mark.parametrize("key", list(MOTIONS))
def test_key_pose_residuals_and_limits(transfers, robots, key):
    t = transfers[key]
    arm = robots[t["side"]]
    for kp, rk in ((t["kp"], t["rk"]), (t["kp23"], t["rk23"])):
        assert rk.q.shape == (t["seg"].num_segments + 1, arm.dof)
        assert rk.frames == t["seg"].boundaries == kp.frames
        assert torch.equal(rk.times, kp.times)
        assert float(rk.residuals_m[rk.reachable].max()) < 5e-3
        assert bool((rk.residuals_m[~rk.reachable] > 5e-3).all())
        assert bool((rk.q >= arm.lower + MARGIN - 1e-12).all())
        assert bool((rk.q <= arm.upper - MARGIN + 1e-12).all())
        hand = arm.link_pose(rk.q)[:, :3, 3]
        assert torch.allclose((hand - kp.positions_robot).norm(dim=-1), rk.residuals_m, atol=1e-9)
        q_start, q_goal, durations = rk.segment_endpoints()
        assert q_start.shape == q_goal.shape == (rk.num_segments, arm.dof)
        assert bool((durations > 0).all())
    # anchored at the shoulder joint centre every key pose is reachable
    assert t["rk23"].num_unreachable == 0
    # anchored at arm_t12 with s ~ 2 the hanging rest poses are out of reach, and say so
    assert 3 <= t["rk"].num_unreachable <= 10
    assert len(t["warnings"]) == t["rk"].num_unreachable
    unreachable = [f for f, ok in zip(t["rk"].frames, t["rk"].reachable.tolist(), strict=True) if not ok]
    for w, frame in zip(t["warnings"], unreachable, strict=True):
        assert f"(frame {frame}," in str(w.message) and "out of reach" in str(w.message)


def test_same_target_as_previous_returns_previous(robots):
    arm = robots["right"]
    g = torch.Generator().manual_seed(3)
    lo, hi = arm.lower + MARGIN, arm.upper - MARGIN
    for _ in range(3):
        q_prev = lo + (hi - lo) * torch.rand(arm.dof, generator=g, dtype=torch.float64)
        x = arm.link_pose(q_prev[None])[0, :3, 3]
        sol = solve_ik(arm, x, q_prev)
        assert torch.equal(sol.q, q_prev)
        assert sol.residual_m == 0.0 and sol.distance_to_previous == 0.0


def test_nearby_target_stays_near_previous(robots):
    """A 5 cm move of the hand needs a small M-step, not a jump to another IK branch."""
    arm = robots["right"]
    q_prev = torch.tensor([0.3, 0.4, 0.6, 0.8, 1.2, 0.2, 0.1, 0.1], dtype=torch.float64)
    x = arm.link_pose(q_prev[None])[0, :3, 3] + torch.tensor([0.05, -0.03, 0.0], dtype=torch.float64)
    sol = solve_ik(arm, x, q_prev)
    assert sol.residual_m < 1e-4
    assert float((sol.q - q_prev).abs().max()) < 0.4


def test_regularised_pick_is_nearest_in_the_regularised_metric(robots):
    """With nearness_regularization eps every seed also descends under plain M: the pick
    reaches the target as the unregularised IK does and is no further from q_prev in
    M(q_prev) + eps I than the unregularised solution."""
    arm = robots["right"]
    g = torch.Generator().manual_seed(5)
    lo, hi = arm.lower + MARGIN, arm.upper - MARGIN
    eps = 0.03
    for _ in range(3):
        q_prev, q_goal = (lo + (hi - lo) * torch.rand(arm.dof, generator=g, dtype=torch.float64) for _ in range(2))
        x = arm.link_pose(q_goal[None])[0, :3, 3]
        plain = solve_ik(arm, x, q_prev)
        regularised = solve_ik(arm, x, q_prev, settings=IKSettings(nearness_regularization=eps))
        assert plain.reachable and regularised.reachable
        W = arm.mass_matrix(q_prev[None])[0] + eps * torch.eye(arm.dof, dtype=torch.float64)
        dq = plain.q - q_prev
        assert regularised.distance_to_previous <= float(dq @ W @ dq) ** 0.5 + 1e-9
        assert bool((regularised.q >= lo - 1e-12).all() and (regularised.q <= hi + 1e-12).all())


@pytest.mark.realdata
def test_unreachable_target_warns_and_returns_closest(shared_data, robots):
    arm = robots["right"]
    motion = load_motion(shared_data / "kit" / "take_book_from_shelf_right_arm_01.xml")
    kp = map_key_poses(motion, "right", arm, (0, 120, 250), robot_shoulder_link="arm_t23_r1")
    shoulder = arm.link_pose(torch.zeros(1, arm.dof, dtype=torch.float64), arm.shoulder_link)
    far = shoulder[0, :3, 3] + torch.tensor([0.0, 2.0, 0.0], dtype=torch.float64)  # 2 m ahead
    positions = kp.positions_robot.clone()
    positions[1] = far
    kp = dataclasses.replace(kp, positions_robot=positions)
    with pytest.warns(
        ReachabilityWarning,
        match=r"key pose 1 \(frame 120, t = 1\.20 s\) is out "
        r"of reach of armar6/right",
    ):
        rk = solve_key_configurations(arm, kp)
    assert rk.reachable.tolist() == [True, False, True]
    # nothing in a dense random sample of the limits gets closer than the returned pose
    g = torch.Generator().manual_seed(0)
    lo, hi = arm.lower + MARGIN, arm.upper - MARGIN
    sample = lo + (hi - lo) * torch.rand(20000, arm.dof, generator=g, dtype=torch.float64)
    best_sampled = float((arm.link_pose(sample)[:, :3, 3] - far).norm(dim=-1).min())
    assert float(rk.residuals_m[1]) <= best_sampled + 1e-3
    assert 0.5 < float(rk.residuals_m[1]) < 2.0


def test_orientation_target(robots):
    arm = robots["left"]
    q_goal = torch.tensor([0.2, -0.5, 0.7, 0.4, 1.0, -0.3, 0.2, -0.4], dtype=torch.float64)
    T = arm.link_pose(q_goal[None])[0]
    sol = solve_ik(arm, T[:3, 3], neutral_configuration(arm), R_target=T[:3, :3])
    assert sol.residual_m < 1e-4 and sol.orientation_error_rad < 1e-3
    # a hand turned 90 deg about its own x axis at the same position: on the position it is
    # reached, the orientation not, so the pose counts as out of reach
    turn = torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]], dtype=torch.float64)
    settings = IKSettings(orientation_weight=1e-3)  # the position wins the weighted sum
    turned = solve_ik(arm, T[:3, 3], q_goal, R_target=T[:3, :3] @ turn, settings=settings)
    assert turned.residual_m < settings.reach_tolerance
    assert turned.orientation_error_rad > settings.orientation_tolerance and not turned.reachable


def test_rotation_error_is_the_rotation_vector_up_to_pi():
    """|log(R* R^T)| is the rotation angle, also at and next to pi (where E - E^T vanishes
    and the plain formula gave 0 for exactly pi); checked against scipy's rotation vector."""
    from scipy.spatial.transform import Rotation

    from geodesic_transfer.retarget.ik import rotation_error

    g = np.random.default_rng(0)
    axes = g.normal(size=(6, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    for angle in (0.0, 1e-8, 0.3, 1.5707963, 3.0, np.pi - 1e-4, np.pi - 1e-7, np.pi):
        vectors = angle * axes
        E = torch.as_tensor(Rotation.from_rotvec(vectors).as_matrix())
        got = rotation_error(E, torch.eye(3, dtype=torch.float64).expand_as(E)).numpy()
        assert np.allclose(np.linalg.norm(got, axis=1), angle, atol=1e-7), angle
        # the same rotation: the vector itself, or (at pi) its antipode
        same = np.allclose(got, vectors, atol=1e-6) or angle > np.pi - 1e-3
        assert same and np.allclose(Rotation.from_rotvec(got).as_matrix(), E.numpy(), atol=1e-6), angle


# ------------------------------------------------------------------------------ mapping
def _synthetic_motion(side: str, q_arm: list[list[float]]) -> Motion:
    arm = mmm_arm(side, 1.8, 100.0)
    q = np.asarray(q_arm, dtype=float)
    F = len(q)
    return Motion(
        "synthetic",
        np.arange(F) * 0.01,
        np.zeros((F, 3)),
        np.broadcast_to(np.eye(3), (F, 3, 3)),
        arm.joint_names,
        q,
        1.8,
        100.0,
    )


def _directions_in_world(arm, kp) -> torch.Tensor:
    """Unit directions from the robot shoulder to the mapped hand targets, in the world."""
    T_base_world = arm.link_pose(torch.zeros(1, arm.dof, dtype=torch.float64), "world")[0]
    R_world_base = T_base_world[:3, :3].T
    v = (kp.positions_robot - kp.robot_shoulder) @ R_world_base.T
    return v / v.norm(dim=-1, keepdim=True)


@pytest.mark.parametrize("side", ["right", "left"])
def test_mapping_conventions(robots, side):
    """In front -> robot forward (world +x, ARMAR-6 faces +x), up -> up, the subject's right
    (left) -> the robot's right (left) = world -y (+y); left arms go to the r0 arm."""
    arm = robots[side]
    abduct = -np.pi / 2 if side == "right" else np.pi / 2  # RSy < 0 abducts; LSy mirrored
    # chain order S x, S z, S y, E x, E z, W x, W y
    q = [
        [np.pi / 2, 0, 0, 0, 0, 0, 0],  # arm straight forward
        [np.pi, 0, 0, 0, 0, 0, 0],  # arm straight up
        [0, 0, abduct, 0, 0, 0, 0],
    ]  # arm out to the side
    motion = _synthetic_motion(side, q)
    kp = map_key_poses(motion, side, arm, (0, 1, 2))
    assert kp.robot_arm == f"armar6/{side}"
    assert torch.equal(kp.R_base_mmm, torch.eye(3, dtype=torch.float64))
    sideways = [1.0, 0, 0] if side == "right" else [-1.0, 0, 0]  # MMM x = subject's right
    human = kp.positions_human / kp.positions_human.norm(dim=-1, keepdim=True)
    expected_human = torch.tensor([[0, 1.0, 0], [0, 0, 1.0], sideways], dtype=torch.float64)
    assert bool(((human * expected_human).sum(-1) > 0.95).all()), human
    world = _directions_in_world(arm, kp)
    robot_side = [0, -1.0, 0] if side == "right" else [0, 1.0, 0]
    expected_world = torch.tensor([[1.0, 0, 0], [0, 0, 1.0], robot_side], dtype=torch.float64)
    assert bool(((world * expected_world).sum(-1) > 0.95).all()), world
    assert kp.scale == pytest.approx(arm.arm_length() / mmm_arm(side, 1.8, 100.0).arm_length())
    # and the positions use it: x_robot = p_shoulder + s R_base_mmm p_human (R_base_mmm = I)
    mapped = kp.robot_shoulder + kp.scale * kp.positions_human @ kp.R_base_mmm.T
    assert torch.allclose(kp.positions_robot, mapped, atol=1e-12) and abs(kp.scale - 1.0) > 0.1
    # the hand of the matching robot arm really goes there (anchored at the shoulder joint)
    kp23 = map_key_poses(motion, side, arm, (0, 1, 2), robot_shoulder_link=f"arm_t23_{R_SUFFIX[side]}")
    assert torch.equal(kp23.positions_robot, kp.positions_robot)  # t23 is the default anchor
    rk = solve_key_configurations(arm, kp)
    assert all(n.endswith(f"_{R_SUFFIX[side]}") for n in rk.joint_names)
    assert float(rk.residuals_m.max()) < 5e-3, rk.residuals_m


def test_robot_body_axes_from_world_link(robots):
    """ARMAR-6: torso x = right, y = forward, z = up, the same axes as the MMM root."""
    for arm in robots.values():
        R = robot_body_axes(arm)
        assert torch.equal(R, torch.eye(3, dtype=torch.float64))
    shoulders = {
        s: robots[s].link_pose(torch.zeros(1, 8, dtype=torch.float64), robots[s].shoulder_link)[0, 0, 3] for s in robots
    }
    assert shoulders["right"] > 0 > shoulders["left"]  # right arm at torso +x


@pytest.mark.realdata
def test_left_arm_motion_maps_to_r0(transfers, robots):
    t = transfers["wave_left"]
    assert t["kp"].robot_arm == "armar6/left" and t["rk"].robot_arm == "armar6/left"
    assert all(n.endswith("_r0") for n in t["rk"].joint_names)
    with pytest.raises(
        RetargetingError, match="the left human arm must go to the robot's left arm, but armar6/right is its right arm"
    ):
        map_key_poses(t["motion"], "left", robots["right"], (0, 10))


@pytest.mark.realdata
def test_both_arms(shared_data, robots):
    motion = load_motion(shared_data / "kit" / "take_book_from_shelf_right_arm_01.xml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ReachabilityWarning)
        out = {
            side: retarget_motion(motion, side, robots[side], tolerance=0.3, method="euclidean")
            for side in ("right", "left")
        }
    assert out["left"].keys.ik.robot_arm == "armar6/left"
    assert out["right"].keys.ik.robot_arm == "armar6/right"
    # the left arm hangs still in this motion: few segments
    assert out["left"].segmentation.num_segments <= out["right"].segmentation.num_segments


# ------------------------------------------------------------------------------ bad input
@pytest.mark.realdata
def test_bad_input_errors(shared_data, robots):
    motion = load_motion(shared_data / "kit" / "take_book_from_shelf_right_arm_01.xml")
    with pytest.raises(RetargetingError, match="unknown arm 'middle'; valid arms are: 'right', 'left'"):
        retarget_motion(motion, "middle", robots["right"], tolerance=0.1)
    with pytest.raises(RetargetingError, match="unknown arm 'centre'"):
        map_key_poses(motion, "centre", robots["right"], (0,))
    names = [n for n in motion.joint_names if not n.startswith("LS")]
    no_left = Motion(
        motion.source,
        motion.timestamps,
        motion.root_position,
        motion.root_rotation,
        names,
        motion.select_joints(names),
        motion.subject_height,
        motion.subject_mass,
    )
    with pytest.raises(MotionError, match="the left arm joint 'LSx_joint' is not in the motion"):
        retarget_motion(no_left, "left", robots["left"], tolerance=0.1)
    for tolerance in (0.0, -0.05):
        with pytest.raises(SegmentationError, match="tolerance must be a positive finite number"):
            retarget_motion(motion, "right", robots["right"], tolerance=tolerance)
    with pytest.raises(RetargetingError, match=r"key frame\(s\) \[500\] are outside"):
        map_key_poses(motion, "right", robots["right"], (0, 500))
    with pytest.raises(RetargetingError, match="joint_margin 2.0 leaves no room"):
        solve_ik(robots["right"], torch.zeros(3), torch.zeros(8), settings=IKSettings(joint_margin=2.0))
    with pytest.raises(RetargetingError, match=r"x_target has shape \(2,\); expected \(3,\)"):
        solve_ik(robots["right"], torch.zeros(2), torch.zeros(8))
    with pytest.raises(RetargetingError, match=r"q_prev has shape \(7,\); expected \(8,\)"):
        solve_ik(robots["right"], torch.zeros(3), torch.zeros(7))
    with pytest.raises(RetargetingError, match="x_target contains NaN or inf"):
        solve_ik(robots["right"], torch.tensor([0.5, float("nan"), 0.9]), torch.zeros(8))
    with pytest.raises(RetargetingError, match="IKSettings.max_iterations must be an integer >= 1, got 0"):
        IKSettings(max_iterations=0)
