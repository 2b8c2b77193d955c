"""The MMM human arm: tables vs the model file, scaling, mass matrix, mirror symmetry, world FK."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from lxml import etree

from geodesic_transfer.errors import RobotModelError
from geodesic_transfer.human import MIRROR_SIGNS, link_name, mmm_arm, world_arm_points
from geodesic_transfer.human import mmm_tables as tables
from geodesic_transfer.human.mmm_arm import _side_name
from geodesic_transfer.motion import load_motion
from geodesic_transfer.robot import RobotArm, parse_urdf

HEIGHT, MASS = 1.83, 100.0
SIDES = ("right", "left")


# ----------------------------------------------------------------------------- mmm.xml oracle
class MMMFile:
    """The nodes of mmm.xml: transform (mm, L = 1 m), joint, physics, markers, parent."""

    def __init__(self, path):
        root = etree.parse(str(path)).getroot()
        self.nodes = {n.get("name"): n for n in root.findall("RobotNode")}
        self.parent = {}
        for name, node in self.nodes.items():
            for child in node.findall("Child"):
                self.parent[child.get("name")] = name

    def transform(self, name) -> np.ndarray:
        T = np.eye(4)
        tr = self.nodes[name].find("Transform")
        if tr is None:
            return T
        m = tr.find("Matrix4x4")
        if m is not None:
            assert m.get("units") == "mm"
            return np.array([[float(m.find(f"row{i}").get(f"c{j}")) for j in range(1, 5)] for i in range(1, 5)])
        t = tr.find("Translation")
        T[:3, 3] = [float(t.get(a)) for a in "xyz"]
        rpy = tr.find("rollpitchyaw")
        assert rpy.get("unit") == "degree" and float(rpy.get("pitch")) == float(rpy.get("yaw")) == 0
        a = math.radians(float(rpy.get("roll")))
        T[:3, :3] = [[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]]
        return T

    def joint(self, name):
        j = self.nodes[name].find("Joint")
        if j is None:
            return None, None, None
        axis = j.find("axis")
        lim = j.find("limits")
        limits = (float(lim.get("lo")), float(lim.get("hi"))) if lim is not None else None
        ax = None if axis is None else tuple(float(axis.get(a)) for a in "xyz")
        return j.get("type"), ax, limits

    def physics(self, name):
        p = self.nodes[name].find("Physics")
        I = p.find("InertiaMatrix")
        inertia = np.array([[float(I.find(f"row{i}").get(f"c{j}")) for j in range(1, 4)] for i in range(1, 4)])
        com = np.array([float(p.find("CoM").get(a)) for a in "xyz"])
        return float(p.find("Mass").get("value")), com, inertia

    def sensors(self):
        out = {}
        for name, node in self.nodes.items():
            for s in node.findall("Sensor"):
                out[s.get("name")] = (name, self.transform_of(s)[:3, 3])
        return out

    @staticmethod
    def transform_of(element):
        m = element.find("Transform/Matrix4x4")
        return np.array([[float(m.find(f"row{i}").get(f"c{j}")) for j in range(1, 5)] for i in range(1, 5)])


@pytest.fixture(scope="module")
def mmm_file(shared_data):
    return MMMFile(shared_data / "mmm" / "mmm.xml")


def _mirror(side):
    return np.array([-1.0, 1.0, 1.0]) if side == "left" else np.ones(3)


# ----------------------------------------------------------------------------- tables vs file
@pytest.mark.realdata
@pytest.mark.parametrize("side", SIDES)
def test_nodes_match_the_model_file(mmm_file, side):
    """Offsets (mm), parents, axes and limits of every torso/arm node equal mmm.xml's."""
    for spec in tables.TORSO_NODES + tables.RIGHT_ARM_NODES:
        name = _side_name(spec.name, side)
        offset_mm = np.asarray(spec.offset) * _mirror(side) * 1000.0
        T = mmm_file.transform(name)
        np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=0)
        np.testing.assert_allclose(offset_mm, T[:3, 3], atol=1e-9, err_msg=name)
        parent = "root_joint" if spec.parent == "root" else _side_name(spec.parent, side)
        assert mmm_file.parent[name] == parent, name
        kind, axis, limits = mmm_file.joint(name)
        if spec.axis is None:
            # fixed here: prismatic scaling nodes, the locked RSCx (limits [0, 0]), hand nodes
            assert kind in (None, "prismatic") or limits == (0.0, 0.0), name
            continue
        assert kind == "revolute"
        assert axis == tuple(float(spec.axis == a) for a in "xyz"), name
        lo, hi = spec.limits
        if side == "left" and spec.axis in "yz":
            lo, hi = -hi, -lo
        assert (lo, hi) == pytest.approx(limits, abs=1e-12), name
    assert mmm_file.parent["root_joint"] == "Virtual_Z"
    # the arm's chain order is x -> z -> y at the shoulder
    p = tables.side_prefix(side)
    assert mmm_file.parent[f"{p}Sz_joint"] == f"{p}Sx_joint"
    assert mmm_file.parent[f"{p}Sy_joint"] == f"{p}Sz_joint"


@pytest.mark.realdata
@pytest.mark.parametrize("side", SIDES)
def test_tcp_matches_the_model_file(mmm_file, side):
    arm = mmm_arm(side, 1.0, 1.0)
    tcp = _side_name("Hand R TCP", side)
    assert mmm_file.parent[tcp] == _side_name("Hand R Root", side)
    assert mmm_file.parent[_side_name("Hand R Root", side)] == f"{arm.prefix}Wy_joint"
    T_file = mmm_file.transform(tcp)
    T_file[:3, 3] /= 1000.0
    T = arm.urdf.joints[tcp + "_joint"].T_parent_joint
    np.testing.assert_allclose(T, T_file, atol=1e-15)


@pytest.mark.realdata
@pytest.mark.parametrize("side", SIDES)
def test_segment_masses_com_inertia_match_the_model_file(mmm_file, side):
    total = 0.0
    arm = mmm_arm(side, HEIGHT, MASS)
    for seg in tables.SEGMENT_INERTIAS:
        node = _side_name(seg.node, side)
        m_file, com_file, I_file = mmm_file.physics(node)
        total += m_file
        assert seg.mass == m_file
        # CoM in mm: equal up to the file's sub-0.05 mm numerical noise
        np.testing.assert_allclose(np.asarray(seg.com) * _mirror(side) * 1e3, com_file, atol=0.05)
        # inertia: right side exact; the file's left side differs by <= 0.6 %
        rtol = 1e-12 if side == "right" else 6e-3
        np.testing.assert_allclose(np.diag(seg.inertia), I_file, rtol=rtol, atol=0)
        # the built model is scaled: mass x M, CoM x L, inertia x M L^2
        inertial = arm.urdf.links[link_name(node)].inertial
        assert inertial.mass == pytest.approx(m_file * MASS, rel=1e-15)
        np.testing.assert_allclose(inertial.com, com_file * 1e-3 * HEIGHT, atol=0.05e-3 * HEIGHT)
        np.testing.assert_allclose(inertial.inertia, I_file * MASS * HEIGHT**2, rtol=rtol, atol=0)
    # the file's masses of the remaining segments bring the total to 1
    others = (
        ["BUNsegment_joint", "HeadSegment_joint"]
        + [f"{p}{s}segment_joint" for p in "RL" for s in "KA"]
        + ["RightFootHeight_joint", "LeftFootHeight_joint"]
    )
    other_arm = [
        _side_name(s.node, "left" if side == "right" else "right")
        for s in tables.SEGMENT_INERTIAS
        if s.node.startswith(("R", "Hand R"))
    ]
    total += sum(mmm_file.physics(n)[0] for n in others + other_arm)
    assert total == pytest.approx(1.0, abs=1e-12)


@pytest.mark.realdata
@pytest.mark.parametrize("side", SIDES)
def test_markers_match_the_model_file(mmm_file, side):
    sensors = mmm_file.sensors()
    arm = mmm_arm(side, 1.0, 1.0)
    for name, (link, offset) in arm.marker_points().items():
        node, off_file = sensors[f"MARKER_{name}"]
        if name[1:] in ("HPS", "IFD"):
            # finger markers: compose the finger-node transforms (fingers at 0) into the palm
            T = mmm_file.transform_of(mmm_file.nodes[node].find(f"Sensor[@name='MARKER_{name}']"))
            while node != _side_name("Hand R Palm", side):
                T = mmm_file.transform(node) @ T
                node = mmm_file.parent[node]
            off_file = T[:3, 3]
            atol = 0.25  # the file's left finger nodes sit up to 0.2 mm off the mirror image
        else:
            atol = 0.05 if side == "left" else 1e-9  # LFRA: 0.04 mm off the mirror image
        assert link == link_name(node), name
        np.testing.assert_allclose(offset * 1e3, off_file, atol=atol, err_msg=name)


def test_published_length_fractions_are_what_the_chain_uses():
    f = tables.SEGMENT_LENGTH_FRACTIONS
    by_name = {s.name: np.asarray(s.offset) for s in tables.TORSO_NODES + tables.RIGHT_ARM_NODES}
    assert by_name["BPSegment_joint"][2] == f["hip_to_pelvis"][0] == 0.040
    assert by_name["BTSegment_joint"][2] == f["pelvis_to_torso"][0] == 0.060
    assert by_name["collarSegment_joint"][2] == f["torso_to_clavicle"][0] == 0.188
    assert by_name["RSCsegment_joint"][0] == f["torso_to_clavicle"][1] == 0.087
    assert by_name["RSsegment_joint"][0] == f["clavicle_to_shoulder"][1] == 0.023
    assert -by_name["REsegment_joint"][2] == f["upper_arm"][0] == 0.188
    assert -by_name["RWsegment_joint"][2] == f["forearm"][0] == 0.145


# ----------------------------------------------------------------------------- the built arm
def _random_q(arm, n=16, seed=0):
    g = torch.Generator().manual_seed(seed)
    u = torch.rand(n, arm.dof, generator=g, dtype=torch.float64)
    return arm.lower + (arm.upper - arm.lower) * u


@pytest.mark.parametrize("side", SIDES)
def test_arm_structure_and_lengths(side):
    arm = mmm_arm(side, HEIGHT, MASS)
    p = "R" if side == "right" else "L"
    assert isinstance(arm, RobotArm)
    assert arm.joint_names == tuple(f"{p}{j}_joint" for j in ("Sx", "Sz", "Sy", "Ex", "Ez", "Wx", "Wy"))
    assert arm.torso_chain.joint_names == tables.TORSO_JOINTS
    assert arm.base_link == arm.shoulder_link == f"{p}Ssegment_link"
    assert arm.end_link == arm.tcp_link == f"Hand {p} TCP"
    hand = math.hypot(0.015, 0.037)  # wrist -> TCP
    assert arm.arm_length() == pytest.approx((0.188 + 0.145 + hand) * HEIGHT, rel=1e-14)
    assert arm.arm_length() == pytest.approx(0.68245262, abs=1e-8)
    q = _random_q(arm)
    pts = arm.point_positions(
        q, [arm.shoulder_link, arm.elbow_link, arm.wrist_link], torch.zeros(3, 3, dtype=torch.float64)
    )
    upper = torch.linalg.norm(pts[:, 1] - pts[:, 0], dim=-1)
    fore = torch.linalg.norm(pts[:, 2] - pts[:, 1], dim=-1)
    torch.testing.assert_close(upper, torch.full_like(upper, 0.188 * HEIGHT), rtol=0, atol=1e-14)
    torch.testing.assert_close(fore, torch.full_like(fore, 0.145 * HEIGHT), rtol=0, atol=1e-14)
    # zero pose: arm straight down along -z of the shoulder frame
    x0 = arm.link_pose(torch.zeros(7, dtype=torch.float64))[:3, 3]
    sx = 1.0 if side == "right" else -1.0
    np.testing.assert_allclose(x0.numpy(), [-sx * 0.015 * HEIGHT, 0.0, -(0.333 + 0.037) * HEIGHT], atol=1e-14)
    # shoulder above the root: (0.087 + 0.023, 0, 0.040 + 0.060 + 0.188) * L
    T = arm.torso_chain.link_pose(torch.zeros(6, dtype=torch.float64))
    np.testing.assert_allclose(T[:3, 3].numpy(), [sx * 0.110 * HEIGHT, 0.0, 0.288 * HEIGHT], atol=1e-14)


def test_bad_arguments():
    with pytest.raises(RobotModelError, match="side"):
        mmm_arm("middle", 1.8, 70)
    with pytest.raises(RobotModelError, match="height"):
        mmm_arm("right", -1.0, 70)
    with pytest.raises(RobotModelError, match="mass"):
        mmm_arm("right", 1.8, float("nan"))


@pytest.mark.parametrize("side", SIDES)
def test_mass_matrix_spd_and_scaling(side):
    arm = mmm_arm(side, HEIGHT, MASS)
    unit = mmm_arm(side, 1.0, 1.0)
    q = _random_q(arm, 32)
    M = arm.mass_matrix(q)
    torch.testing.assert_close(M, M.transpose(-1, -2), rtol=0, atol=0)
    eig = torch.linalg.eigvalsh(M)
    assert bool((eig > 0).all()), eig.min()
    # M scales with mass * height^2
    torch.testing.assert_close(M, unit.mass_matrix(q) * MASS * HEIGHT**2, rtol=1e-12, atol=1e-15)
    # only the upper arm, forearm and hand move: M[0,0] at q = 0 is their inertia about RSx
    m = {s.segment: s for s in tables.SEGMENT_INERTIAS}
    q0 = torch.zeros(7, dtype=torch.float64)
    M0 = unit.mass_matrix(q0)
    z_up = -0.188 + 0.106
    z_fore = -0.333 + 0.0826
    z_hand = -0.333 - 0.0546
    expected = (
        m["upper_arm"].mass * z_up**2
        + m["upper_arm"].inertia[0]
        + m["forearm"].mass * z_fore**2
        + m["forearm"].inertia[0]
        + m["hand"].mass * z_hand**2
        + m["hand"].inertia[0]
    )
    assert float(M0[0, 0]) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("side", SIDES)
def test_mass_matrix_equals_finite_difference_kinetic_energy(side):
    """1/2 qd^T M qd equals the kinetic energy from finite-difference link motion."""
    arm = mmm_arm(side, HEIGHT, MASS)
    q = _random_q(arm, 4, seed=3)
    qd = torch.randn(4, 7, generator=torch.Generator().manual_seed(4), dtype=torch.float64)
    h = 1e-6
    links = [arm.elbow_link, arm.wrist_link, arm.palm_link]
    T_plus = torch.stack([arm.link_pose(q + h * qd, n) for n in links], 1)
    T_minus = torch.stack([arm.link_pose(q - h * qd, n) for n in links], 1)
    T = torch.stack([arm.link_pose(q, n) for n in links], 1)
    energy = torch.zeros(4, dtype=torch.float64)
    for i, name in enumerate(links):
        inertial = arm.urdf.links[name].inertial
        com = torch.tensor(inertial.com)

        def c(T_, i=i, com=com):
            return torch.einsum("bij,j->bi", T_[:, i, :3, :3], com) + T_[:, i, :3, 3]

        v = (c(T_plus) - c(T_minus)) / (2 * h)
        dR = (T_plus[:, i, :3, :3] - T_minus[:, i, :3, :3]) / (2 * h)
        W = dR @ T[:, i, :3, :3].transpose(-1, -2)  # skew(omega), world axes
        w = torch.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], -1)
        R = T[:, i, :3, :3]
        I_world = R @ torch.tensor(inertial.inertia) @ R.transpose(-1, -2)
        energy += 0.5 * inertial.mass * (v * v).sum(-1)
        energy += 0.5 * torch.einsum("bi,bij,bj->b", w, I_world, w)
    torch.testing.assert_close(arm.kinetic_energy(q, qd), energy, rtol=1e-8, atol=0)


@pytest.mark.parametrize("side", SIDES)
def test_mass_matrix_equals_pinocchio_on_the_exported_urdf(side):
    pin = pytest.importorskip("pinocchio")
    arm = mmm_arm(side, HEIGHT, MASS)
    text = arm.to_urdf_string()
    # the export parses back into the same model
    again = RobotArm(parse_urdf(text), arm.base_link, arm.end_link, robot="mmm", arm=side)
    q = _random_q(arm, 8, seed=5)
    torch.testing.assert_close(again.mass_matrix(q), arm.mass_matrix(q), rtol=1e-15, atol=0)
    full = pin.buildModelFromXML(text)
    locked = [full.getJointId(n) for n in full.names[1:] if n not in arm.joint_names]
    model = pin.buildReducedModel(full, locked, pin.neutral(full))
    assert tuple(model.names[1:]) == arm.joint_names
    data = model.createData()
    for k in range(q.shape[0]):
        M = pin.crba(model, data, q[k].numpy())
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(arm.mass_matrix(q[k]).numpy(), M, rtol=1e-12, atol=1e-14)
        pin.framesForwardKinematics(model, data, q[k].numpy())
        T_base = data.oMf[model.getFrameId(arm.base_link)]
        T_tcp = data.oMf[model.getFrameId(arm.tcp_link)]
        np.testing.assert_allclose(arm.link_pose(q[k]).numpy(), (T_base.inverse() * T_tcp).homogeneous, atol=1e-14)


def test_left_arm_mirrors_the_right():
    right, left = mmm_arm("right", HEIGHT, MASS), mmm_arm("left", HEIGHT, MASS)
    S = torch.tensor(MIRROR_SIGNS, dtype=torch.float64)
    torch.testing.assert_close(left.mirror_signs, S)
    # limits: x joints equal, y/z joints mirrored
    lo = torch.where(S > 0, right.lower, -right.upper)
    hi = torch.where(S > 0, right.upper, -right.lower)
    torch.testing.assert_close(left.lower, lo)
    torch.testing.assert_close(left.upper, hi)
    q = _random_q(right, 32, seed=7)
    flip = torch.tensor([-1.0, 1.0, 1.0], dtype=torch.float64)
    for r_link in (right.elbow_link, right.wrist_link, right.palm_link, right.tcp_link):
        l_link = _side_name(r_link, "left")
        T_r = right.link_pose(q, r_link)
        T_l = left.link_pose(q * S, l_link)
        torch.testing.assert_close(T_l[:, :3, 3], T_r[:, :3, 3] * flip, rtol=0, atol=1e-14)
        # orientation: R_L = F R_R F with F = diag(-1, 1, 1)
        F = torch.diag(flip)
        torch.testing.assert_close(T_l[:, :3, :3], F @ T_r[:, :3, :3] @ F, rtol=0, atol=1e-14)
    M_r, M_l = right.mass_matrix(q), left.mass_matrix(q * S)
    torch.testing.assert_close(M_l, S[:, None] * M_r * S[None, :], rtol=1e-12, atol=1e-15)
    assert left.arm_length() == right.arm_length()
    T_r = right.torso_chain.link_pose(torch.zeros(6, dtype=torch.float64))
    T_l = left.torso_chain.link_pose(torch.zeros(6, dtype=torch.float64))
    torch.testing.assert_close(T_l[:3, 3], T_r[:3, 3] * flip)
    # arm markers mirror too (except BAK, which the KIT marker set places asymmetrically);
    # centre-line markers are shared
    mr, ml = right.marker_points(), left.marker_points()
    assert len(mr) == len(ml) == len(tables.MARKERS)
    for m in tables.MARKERS:
        if not m.side_free:
            np.testing.assert_array_equal(ml[m.name][1], mr[m.name][1])
            assert ml[m.name][0] == mr[m.name][0]
        elif m.name != "BAK":
            np.testing.assert_allclose(ml["L" + m.name][1], mr["R" + m.name][1] * flip.numpy(), atol=0)


def test_clavicle_variant():
    arm = mmm_arm("right", HEIGHT, MASS, include_clavicle=True)
    plain = mmm_arm("right", HEIGHT, MASS)
    assert arm.joint_names == ("RSCz_joint", "RSCy_joint") + plain.joint_names
    assert arm.base_link == "collarSegment_link" and arm.shoulder_link == "RSsegment_link"
    assert arm.arm_length() == pytest.approx(plain.arm_length(), rel=1e-14)
    q = _random_q(plain, 8)
    q9 = torch.cat([torch.zeros(8, 2, dtype=torch.float64), q], 1)
    T_collar_shoulder = arm.link_pose(q9, "RSsegment_link")
    torch.testing.assert_close(T_collar_shoulder @ plain.link_pose(q), arm.link_pose(q9))
    # with the clavicle at rest the 9-DoF mass matrix contains the 7-DoF one
    torch.testing.assert_close(arm.mass_matrix(q9)[:, 2:, 2:], plain.mass_matrix(q))


# ----------------------------------------------------------------------------- world placement
@pytest.mark.realdata
def test_world_arm_points_on_a_recording(shared_data):
    motion = load_motion(shared_data / "kit" / "take_book_from_shelf_right_arm_01.xml")
    pts = world_arm_points(motion, "right")
    assert set(pts) == {"shoulder", "elbow", "wrist", "tcp"}
    for x in pts.values():
        assert x.shape == (motion.num_frames, 3)
    L = motion.subject_height
    np.testing.assert_allclose(np.linalg.norm(pts["elbow"] - pts["shoulder"], axis=1), 0.188 * L, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(pts["wrist"] - pts["elbow"], axis=1), 0.145 * L, atol=1e-12)
    # root frame axes: x = subject's right, y = forward, z = up
    R, p0 = motion.root_rotation, motion.root_position
    shoulder_root = np.einsum("tji,tj->ti", R, pts["shoulder"] - p0)
    assert (shoulder_root[:, 0] > 0.15).all()  # right shoulder on +x
    assert (shoulder_root[:, 2] > 0.45).all()  # about 0.29 L above the pelvis
    reach = np.einsum("tji,tj->ti", R, pts["tcp"] - pts["shoulder"])
    assert reach[:, 1].max() > 0.55  # the hand reaches forward (+y) to the shelf
    assert reach[0, 2] < -0.5  # and starts hanging down
    # shoulder height in the world: about 1.45 m for a 1.83 m subject
    assert 1.35 < np.median(pts["shoulder"][:, 2]) < 1.55
    arm = mmm_arm("right", L, motion.subject_mass)
    T_tcp = arm.world_link_poses(motion).numpy()
    np.testing.assert_allclose(T_tcp[:, :3, 3], pts["tcp"], atol=1e-12)
    T_collar = arm.world_link_poses(motion, "collarSegment_link").numpy()
    T_base = arm.base_poses(motion).numpy()
    np.testing.assert_allclose(T_base[:, :3, :3], T_collar[:, :3, :3], atol=1e-12)
    # the clavicle variant gives the same points (clavicle joints are 0 in the motion)
    pts9 = world_arm_points(motion, "right", mmm_arm("right", L, motion.subject_mass, include_clavicle=True))
    for k in pts:
        np.testing.assert_allclose(pts9[k], pts[k], atol=1e-12)
