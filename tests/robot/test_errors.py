"""Bad input gets a clear error that says what is allowed."""

import pytest
import torch

from geodesic_transfer.errors import ConfigurationError, RobotModelError
from geodesic_transfer.robot import load_robot, parse_urdf

GOOD = """<robot name="two">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1"/></inertial></link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/>
  </joint>
</robot>"""


def test_unknown_robot_and_arm_list_valid_names():
    with pytest.raises(RobotModelError, match=r"unknown robot 'atlas'.*armar6 \(arms: right, left\).*panda"):
        load_robot("atlas")
    with pytest.raises(RobotModelError, match=r"no arm 'middle'; valid arms are: right, left"):
        load_robot("armar6", "middle")


def test_missing_and_malformed_urdf(tmp_path):
    with pytest.raises(RobotModelError, match="does not exist"):
        load_robot(tmp_path / "nope.urdf", base_link="base", end_link="l1")
    bad = tmp_path / "bad.urdf"
    bad.write_text(GOOD.replace('xyz="0 0 0.1"', 'xyz="0 0"'))
    with pytest.raises(RobotModelError, match=r"<origin> at line 6: xyz='0 0' is not 3 finite numbers"):
        load_robot(bad, base_link="base", end_link="l1")
    broken = tmp_path / "broken.urdf"
    broken.write_text(GOOD.replace("</robot>", "</robo>"))
    with pytest.raises(RobotModelError, match="not well-formed XML.*line 9"):
        load_robot(broken, base_link="base", end_link="l1")
    with pytest.raises(RobotModelError, match=r"joint 'j1' <child> names link 'l2'"):
        parse_urdf(GOOD.replace('child link="l1"', 'child link="l2"'))
    with pytest.raises(RobotModelError, match=r"revolute joint 'j1' has no <limit>"):
        parse_urdf(GOOD.replace('<limit lower="-1" upper="1" velocity="1" effort="1"/>', ""))


def test_generic_urdf_and_bad_links(tmp_path):
    path = tmp_path / "two.urdf"
    path.write_text(GOOD)
    arm = load_robot(path, base_link="base", end_link="l1")
    assert arm.dof == 1 and arm.joint_names == ("j1",)
    assert arm.mass_matrix(torch.zeros(1, 1, dtype=torch.float64))[0, 0, 0] == pytest.approx(0.1)
    with pytest.raises(RobotModelError, match=r"end_link 'hand' is not a link.*links are: base, l1"):
        load_robot(path, base_link="base", end_link="hand")
    with pytest.raises(RobotModelError, match="base_link= and end_link="):
        load_robot(path)
    with pytest.raises(RobotModelError, match=r"base_link 'palm' is not a link"):
        load_robot("armar6", "right", base_link="palm")


def test_continuous_joint_needs_limits(tmp_path):
    path = tmp_path / "c.urdf"
    path.write_text(GOOD.replace('type="revolute"', 'type="continuous"'))
    with pytest.raises(RobotModelError, match=r"'continuous' and has no limits.*limits=\{'j1'"):
        load_robot(path, base_link="base", end_link="l1")
    arm = load_robot(path, base_link="base", end_link="l1", limits={"j1": (-3.0, 3.0)})
    assert float(arm.upper[0]) == 3.0


def test_bad_configurations():
    arm = load_robot("armar6", "right")
    with pytest.raises(ConfigurationError, match=r"shape \(2, 7\); armar6/right expects \(B, 8\)"):
        arm.mass_matrix(torch.zeros(2, 7, dtype=torch.float64))
    with pytest.raises(ConfigurationError, match="dtype torch.int64; use a floating dtype"):
        arm.forward_kinematics(torch.zeros(2, 8, dtype=torch.long))
    q = torch.zeros(3, 8, dtype=torch.float64)
    q[1, 4] = float("nan")
    with pytest.raises(ConfigurationError, match=r"NaN or inf \(first at batch 1, joint 'arm_t56_joint_r1'\)"):
        arm.mass_matrix(q)
    with pytest.raises(ConfigurationError, match="must be a torch.Tensor"):
        arm.mass_matrix([0.0] * 8)
    with pytest.raises(RobotModelError, match=r"torso_height 0.5 m is outside"):
        load_robot("armar6", "right", torso_height=0.5)


def test_a_configuration_changed_in_place_is_checked_again_inside_a_kinematics_block():
    """Inside shared_kinematics the last tensor found finite is not checked again, unless it
    changed in place since (its version); a NaN in it or in another tensor is still refused,
    and outside the block nothing is remembered."""
    from geodesic_transfer.robot.kinematics_cache import shared_kinematics

    arm = load_robot("armar6", "right")
    q = torch.zeros(2, 8, dtype=torch.float64)
    with shared_kinematics():
        arm.mass_matrix(q)
        q[0, 3] = float("nan")  # in place: a new version of the same tensor
        with pytest.raises(ConfigurationError, match=r"NaN or inf \(first at batch 0"):
            arm.mass_matrix(q)
        other = torch.zeros(2, 8, dtype=torch.float64)
        arm.forward_kinematics(other)
        other2 = other.clone()
        other2[1, 0] = float("inf")
        with pytest.raises(ConfigurationError, match="NaN or inf"):
            arm.forward_kinematics(other2)
    assert arm._finite_last is None  # dropped with the block
    a = torch.zeros(1, 8, dtype=torch.float64)
    arm.mass_matrix(a)
    a.numpy()[0, 0] = float("nan")  # a change autograd's version does not see
    with pytest.raises(ConfigurationError, match="NaN or inf"):
        arm.mass_matrix(a)  # outside a block every call checks


def test_armar6_sub_chains_and_frozen_joint_conflicts():
    """A chain chosen with base_link/end_link gets the default limits of its own continuous
    joints only and may include the torso; a fixed joint cannot be frozen; a torso height
    given twice with different values is refused."""
    short = load_robot("armar6", "right", end_link="arm_t34_r1")
    assert short.dof == 3 and float(short.upper[1]) == pytest.approx(torch.pi)  # t23: [-pi, pi]
    with_torso = load_robot("armar6", "right", base_link="platform")
    assert "torso_joint" in with_torso.joint_names and with_torso.dof == 9
    with pytest.raises(RobotModelError, match="torso joint is a joint of the chain platform -> hand_fixed_r1"):
        load_robot("armar6", "right", base_link="platform", torso_height=-0.2)
    with pytest.raises(RobotModelError, match="torso_height=-0.2 and frozen_joints\\['torso_joint'\\]=0.1 disagree"):
        load_robot("armar6", "right", torso_height=-0.2, frozen_joints={"torso_joint": 0.1})
    # 0.0 is a height like any other, not "not given": it disagrees with a frozen -0.1 too
    with pytest.raises(RobotModelError, match="torso_height=0.0 and frozen_joints\\['torso_joint'\\]=-0.1 disagree"):
        load_robot("armar6", "right", torso_height=0.0, frozen_joints={"torso_joint": -0.1})
    with pytest.raises(RobotModelError, match="torso joint is a joint of the chain"):
        load_robot("armar6", "right", base_link="platform", torso_height=0.0)
    assert load_robot("armar6", "right", frozen_joints={"torso_joint": -0.1}).frozen_values["torso_joint"] == -0.1
    assert load_robot("armar6", "right").frozen_values["torso_joint"] == 0.0
    with pytest.raises(
        RobotModelError,
        match="torso_height=-0.1 applies to robots with a torso joint in their entry; robot 'panda' has none",
    ):
        load_robot("panda", torso_height=-0.1)
    fixed = next(j.name for j in short.urdf.joints.values() if j.type == "fixed")
    with pytest.raises(RobotModelError, match=f"frozen joint '{fixed}' is a fixed joint"):
        load_robot("armar6", "right", frozen_joints={fixed: 0.0})


def test_jacobian_of_a_point_given_as_a_list_is_float64():
    arm = load_robot("armar6", "right")
    q = ((arm.lower + arm.upper) / 2)[None]
    point = [0.012345678901, -0.0234567890123, 0.0345678901234]
    exact = arm.jacobian(q, point=torch.tensor(point, dtype=torch.float64))
    assert torch.equal(arm.jacobian(q, point=point), exact)


@pytest.mark.parametrize(
    "kwargs, argument",
    [
        ({"arm": "middle"}, "arm"),
        ({"torso_height": 0.5}, "torso_height"),
        ({"torso_height": -0.2, "frozen_joints": {"torso_joint": 0.1}}, "torso_height"),
        ({"base_link": "platform", "torso_height": -0.2}, "torso_height"),
        ({"name": "panda", "arm": None, "torso_height": -0.1}, "torso_height"),
        ({"limits": {"bogus": (0.0, 1.0)}}, "limits"),
        ({"limits": {"arm_t12_joint_r1": (1.0, -1.0)}}, "limits"),
        ({"limits": {"arm_t12_joint_r1": "wide"}}, "limits"),
        ({"end_link": "nope"}, None),  # not an argument a config sets: the message names it
    ],
)
def test_robot_errors_name_the_argument_at_fault(kwargs, argument):
    """RobotModelError.argument says which load_robot argument was refused: the experiment
    config maps it to its robot.<field> instead of guessing from the message text."""
    with pytest.raises(RobotModelError) as refused:
        load_robot(**{"name": "armar6", "arm": "right", **kwargs})
    assert refused.value.argument == argument
