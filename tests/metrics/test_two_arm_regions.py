"""Arm-arm regions of a two-arm model: both witness points move, the direction is pulled back
through the relative Jacobian of both; strict avoidance between two moving planar arms."""

import pytest
import torch

from geodesic_transfer.collision.primitives import Capsule, capsule_capsule
from geodesic_transfer.collision.providers import SelfCollisionProvider
from geodesic_transfer.geodesics.bvp import SolverSettings, solve_geodesic
from geodesic_transfer.metrics import JointLimitMetric, KineticEnergyMetric, TaskSpaceRegionMetric, make_barrier
from geodesic_transfer.metrics.task_space import (
    RegionDistances,
    distance_gradients,
    relative_jacobians,
    signed_distances,
)
from geodesic_transfer.robot.model import RobotArm
from geodesic_transfer.robot.two_arms import TwoArmModel, load_two_arms
from geodesic_transfer.robot.urdf import parse_urdf

DT = torch.float64
LENGTHS = (0.6, 0.5)
RADIUS = 0.05
BASE_Y = 0.5  # the shoulders at y = -0.5 (right) and +0.5 (left)
# each arm is planar: the right arm turns about z (it moves in the plane z = 0, pointing along
# +x at q = 0), the left arm about x (in the plane x = 0, pointing along +z): the two planes
# meet on the y axis, where the arms can hit each other and pass around each other
ARMS = {"r": ((0.0, -BASE_Y, 0.0), "0 0 1", "{} 0 0"), "l": ((0.0, BASE_Y, 0.0), "1 0 0", "0 0 {}")}


def _two_planar_arms_urdf() -> str:
    links, joints = ['<link name="base"/>'], []
    for side, (shoulder, axis, along) in ARMS.items():
        parent, origin = "base", " ".join(str(v) for v in shoulder)
        for i, length in enumerate(LENGTHS, start=1):
            izz = length**2 / 12
            com = along.format(length / 2)
            links.append(
                f'<link name="{side}{i}"><inertial><origin xyz="{com}"/><mass value="1"/>'
                f'<inertia ixx="{izz}" iyy="{izz}" izz="{izz}"/></inertial></link>'
            )
            joints.append(
                f'<joint name="{side}_joint{i}" type="revolute"><parent link="{parent}"/><child link="{side}{i}"/>'
                f'<origin xyz="{origin}"/><axis xyz="{axis}"/>'
                '<limit lower="-3.1" upper="3.1" velocity="3" effort="10"/></joint>'
            )
            parent, origin = f"{side}{i}", along.format(length)
        links.append(f'<link name="{side}_tip"/>')
        joints.append(
            f'<joint name="{side}_tip_joint" type="fixed"><parent link="{parent}"/><child link="{side}_tip"/>'
            f'<origin xyz="{origin}"/></joint>'
        )
    return '<robot name="two_planar">' + "".join(links + joints) + "</robot>"


@pytest.fixture(scope="module")
def toy() -> TwoArmModel:
    urdf = parse_urdf(_two_planar_arms_urdf(), source="<two planar arms>")
    right = RobotArm(urdf, "base", "r_tip", robot="two_planar", arm="right")
    left = RobotArm(urdf, "base", "l_tip", robot="two_planar", arm="left")
    return TwoArmModel(right, left)


class ArmArmCapsules:
    """The four capsule pairs (right link, left link) of the toy, both links moving."""

    kind = "self"

    def __init__(self, model: TwoArmModel):
        self.arm = model
        pairs = [(f"r{i}", f"l{j}") for i in (1, 2) for j in (1, 2)]
        self.num_regions = len(pairs)
        self.link_a = torch.tensor([model.link_index(a) for a, _ in pairs])
        self.link_b = torch.tensor([model.link_index(b) for _, b in pairs])
        self.ends = {}
        for side, (_, _, along) in ARMS.items():
            for i, length in enumerate(LENGTHS, start=1):
                end = [float(v) for v in along.format(length).split()]
                self.ends[f"{side}{i}"] = torch.tensor([[0.0, 0.0, 0.0], end], dtype=DT)
        self.pairs = pairs

    def distances(self, q: torch.Tensor) -> RegionDistances:
        q = self.arm.check_configuration(q)
        d, n, xa, xb = [], [], [], []
        for a, b in self.pairs:
            pa = self.arm.point_positions(q, [a, a], self.ends[a])
            pb = self.arm.point_positions(q, [b, b], self.ends[b])
            r = torch.full(q.shape[:1], RADIUS, dtype=DT)
            res = capsule_capsule(Capsule(pa[:, 0], pa[:, 1], r), Capsule(pb[:, 0], pb[:, 1], r))
            d.append(res.distance)
            n.append(res.normal)
            xa.append(res.point_a)
            xb.append(res.point_b)
        st = lambda v: torch.stack(v, 1)  # noqa: E731
        return RegionDistances(st(d), st(n), self.link_a, None, self.link_b, None, st(xa), st(xb))


def _in_link(T, x):
    """Base-frame points x (B, R, 3) in the frames T (B, R, 4, 4)."""
    R, p = T[..., :3, :3], T[..., :3, 3]
    return ((x - p)[..., None, :] @ R)[..., 0, :]  # R^T (x - p)


def _fd(f, q, eps=1e-6):
    cols = []
    for k in range(q.shape[-1]):
        dq = torch.zeros_like(q)
        dq[..., k] = eps
        cols.append((f(q + dq) - f(q - dq)) / (2 * eps))
    return torch.stack(cols, -1)


def _random_q(model, n, seed, scale=1.0):
    g = torch.Generator().manual_seed(seed)
    u = torch.rand(n, model.dof, generator=g, dtype=DT)
    mid = (model.lower + model.upper) / 2
    return mid + scale * (model.upper - model.lower) * (u - 0.5)


def test_toy_relative_jacobian_and_direction_match_finite_differences(toy):
    provider = ArmArmCapsules(toy)
    q = _random_q(toy, 6, 0, 0.8)
    result = provider.distances(q)
    frames = toy.joint_frames(q)
    grad = distance_gradients(toy, q, frames, result)
    assert torch.allclose(grad, _fd(lambda x: provider.distances(x).distance, q), atol=1e-7)
    # J_r = J_a - J_b with the witness points held on their links: both arms' columns filled
    J = relative_jacobians(toy, q, result, frames)
    T = toy.link_transforms(q)
    local_a = _in_link(T[:, provider.link_a], result.position_a)
    local_b = _in_link(T[:, provider.link_b], result.position_b)
    for i in range(6):

        def relative(x, i=i):
            a = toy.point_positions(x[None], provider.link_a, local_a[i])[0]
            return a - toy.point_positions(x[None], provider.link_b, local_b[i])[0]

        assert torch.allclose(J[i], _fd(relative, q[i]), atol=1e-8)
        assert J[i, :, :, :2].abs().max() > 0.1 and J[i, :, :, 2:].abs().max() > 0.1  # both arms move


def test_armar_arm_arm_direction_matches_finite_differences():
    model = load_two_arms("armar6")
    provider = SelfCollisionProvider(model)
    arm_arm = [
        r
        for r, (a, b) in enumerate(zip(provider.link_a.tolist(), provider.link_b.tolist(), strict=True))
        if b >= 0 and model.arm_of_link(model.link_names[a]) != model.arm_of_link(model.link_names[b])
    ]
    assert len(arm_arm) == 77  # every capsule pair the model keeps between the two arms, once
    q = _random_q(model, 3, 1, 0.3)
    metric = TaskSpaceRegionMetric(model, provider, make_barrier("inv", sigma=1.0), direction="gradient")
    frames = model.joint_frames(q)
    result = provider.witnesses(q, frames)
    w = metric._geometry(q, frames, result).direction
    fd = _fd(lambda x: signed_distances(provider, x), q)
    assert torch.allclose(w[:, arm_arm], -fd[:, arm_arm], atol=1e-7)
    assert fd[:, arm_arm, :8].abs().max() > 0.05 and fd[:, arm_arm, 8:].abs().max() > 0.05


def _toy_metric(toy, provider):
    M = KineticEnergyMetric(toy)
    barrier = make_barrier("compact", sigma=0.1, d0=0.05)
    joint = JointLimitMetric(toy.lower, toy.upper, make_barrier("compact", sigma=0.1, d0=0.2), relative_to=M)
    return M + joint + TaskSpaceRegionMetric(toy, provider, barrier, relative_to=M)


@pytest.mark.parametrize("pairs", [12, pytest.param(100, marks=pytest.mark.slow)])
def test_strict_avoidance_between_two_moving_planar_arms(toy, pairs):
    """``pairs`` (100 in the slow run) random start/goal pairs of both arms at once whose
    straight line passes within the barrier's support (5 cm) of the other arm: every solve
    converges and is certified on dense samples, no sample of 2001 per path inside an arm-arm
    region or beyond a joint limit, where the geodesics of M alone between the same end points
    run the arms into each other."""
    provider = ArmArmCapsules(toy)
    metric = _toy_metric(toy, provider)
    g = torch.Generator().manual_seed(11)
    ends = []
    s = torch.linspace(0, 1, 201, dtype=DT)[:, None]
    while len(ends) < pairs:
        q = toy.lower + 0.2 + (toy.upper - toy.lower - 0.4) * torch.rand(2, toy.dof, generator=g, dtype=DT)
        closest = float(provider.distances(q[0] + s * (q[1] - q[0])).distance.min())
        if 0.005 < closest < 0.04:
            ends.append(q)
    ends = torch.stack(ends)
    settings = SolverSettings(num_control_points=6, num_samples=32, max_iterations=150)
    sol = solve_geodesic(metric, ends[:, 0], ends[:, 1], settings)
    assert bool(sol.success.all()), [r for r, c in zip(sol.reasons, sol.success.tolist(), strict=True) if not c]
    t = torch.linspace(0, 1, 2001, dtype=DT)
    flat = sol.positions(t).reshape(-1, toy.dof)
    closest = provider.distances(flat).distance.min(-1).values.reshape(len(ends), -1).min(-1).values
    assert float(closest.min()) > 0
    assert bool(((flat > toy.lower) & (flat < toy.upper)).all())
    kinetic = solve_geodesic(KineticEnergyMetric(toy), ends[:, 0], ends[:, 1], settings)
    closest_m = provider.distances(kinetic.positions(t).reshape(-1, toy.dof)).distance.min(-1).values
    closest_m = closest_m.reshape(len(ends), -1).min(-1).values
    if pairs >= 100:  # M alone runs the arms into each other (8 of the 100)
        assert int((closest_m <= 0).sum()) >= 5
