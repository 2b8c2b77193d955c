"""`geodesic-transfer fit-collision` on a robot given only by an entry file and a URDF of
primitives: spheres and cylinders become capsules as they are, a static box stays a box,
adjacent pairs are excluded, the others classified by sampling, and the file loads again."""

from __future__ import annotations

import json

import numpy as np
import pytest

from geodesic_transfer.cli import main
from geodesic_transfer.collision.robot_geometry import load_collision_model
from geodesic_transfer.errors import RobotModelError
from geodesic_transfer.robot import load_robot
from geodesic_transfer.robot.entry import load_robot_entry
from geodesic_transfer.robot.registry import robot_spec

URDF = """<robot name="stick">
  <link name="base"><collision><origin xyz="0 0 -0.3"/><geometry><box size="0.2 0.3 0.2"/></geometry></collision>
    <inertial><mass value="5"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="upper"><collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.04" length="0.3"/></geometry>
    </collision><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="lower"><collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.03" length="0.3"/></geometry>
    </collision><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="hand"><collision><geometry><sphere radius="0.05"/></geometry></collision>
    <inertial><mass value="0.3"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="upper"/><child link="lower"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-2.8" upper="2.8" effort="10" velocity="2"/></joint>
  <joint name="j3" type="continuous"><parent link="lower"/><child link="hand"/><origin xyz="0 0 0.33"/>
    <axis xyz="0 0 1"/></joint>
</robot>
"""

ENTRY = """name: stick
description: a planar two-link arm of primitives
urdf: {path: stick.urdf}
collision: stick_collision.json
arms:
  arm:
    base_link: base
    end_link: hand
    shoulder_link: upper
    limits: {j3: [-pi, pi]}
"""


@pytest.fixture
def entry(tmp_path):
    (tmp_path / "stick.urdf").write_text(URDF)
    (tmp_path / "stick.yaml").write_text(ENTRY)
    return tmp_path / "stick.yaml"


def test_fit_collision_from_an_entry_file(entry, tmp_path, capsys):
    out = tmp_path / "stick_collision.json"
    assert main(["fit-collision", str(entry), "--out", str(out), "--samples", "400"]) == 0
    assert "arm: kept" in capsys.readouterr().out
    arm = load_robot(str(entry))
    assert arm.robot == "stick" and arm.dof == 3 and float(arm.upper[2]) == pytest.approx(np.pi)
    model = load_collision_model(out, links=arm.link_names)
    assert model.robot == "stick"
    upper, hand, base = model.body("upper"), model.body("hand"), model.body("base")
    assert upper.kind == "capsule" and upper.radius == pytest.approx(0.04)
    assert np.linalg.norm(upper.b - upper.a) == pytest.approx(0.3)
    assert hand.kind == "capsule" and hand.radius == pytest.approx(0.05) and np.allclose(hand.a, hand.b)
    assert (
        base.kind == "box" and np.allclose(base.half_size, [0.1, 0.15, 0.1]) and np.allclose(base.center, [0, 0, -0.3])
    )
    excluded = {(p.link_a, p.link_b): p.reason for p in model.excluded["arm"]}
    assert excluded[("upper", "base")] == "adjacent" and excluded[("lower", "upper")] == "adjacent"
    assert excluded[("hand", "lower")] == "adjacent"  # one joint (j3) between them
    # the hand can fold back onto the base: a pair kept for the barrier
    assert ("hand", "base") in {(p.link_a, p.link_b) for p in model.self_pairs("arm")}
    data = json.loads(out.read_text())
    assert data["provenance"]["generated_by"].startswith("geodesic-transfer fit-collision")
    # the entry names the file next to it: the arm's providers find it
    assert load_robot_entry(entry).collision_path() == out


def test_fit_collision_refuses_an_existing_file(entry, tmp_path, capsys):
    out = tmp_path / "taken.json"
    out.write_text("{}")
    assert main(["fit-collision", str(entry), "--out", str(out)]) == 2
    assert "--overwrite" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda s: s.replace("name: stick\n", ""), r"name: is missing"),
        (lambda s: s.replace("shoulder_link: upper", "shoulder: upper"), r"arms.arm.shoulder: unknown key"),
        (lambda s: s.replace("[-pi, pi]", "[1, -1]"), r"arms.arm.limits.j3: needs lower < upper"),
        (lambda s: s.replace("[-pi, pi]", "[-pi, tau]"), r"arms.arm.limits.j3\[1\]: must be a finite number"),
        (lambda s: s.replace("urdf: {path: stick.urdf}", "urdf: {package: x}"), r"urdf: needs path"),
        (lambda s: s + "colour: red\n", r"colour: unknown key"),
        (lambda s: s + "time_to_full_speed: 0\n", r"time_to_full_speed: must be > 0"),
        (lambda s: s.replace("  arm:\n", "  middle:\n"), r"arms.middle: an arm is named right, left or"),
        (lambda s: s + "fit: {split_gain: 1.2}\n", r"fit.split_gain: must be in \(0, 1\)"),
        (lambda s: s + "fit: {max_boxes: 2.5}\n", r"fit.max_boxes: must be an integer >= 1"),
        (lambda s: s + "fit: {boxes: 4}\n", r"fit.boxes: unknown key; allowed keys are: box_factor, max_boxes"),
        (lambda s: s + "fit: {links: {base: {max_boxes: 0}}}\n", r"fit.links.base.max_boxes: must be an integer"),
    ],
)
def test_bad_robot_entries_name_the_field(entry, edit, message):
    entry.write_text(edit(ENTRY))
    with pytest.raises(RobotModelError, match=message):
        load_robot_entry(entry)


def test_the_entry_sets_the_shape_rules_and_the_command_line_overrides_them(entry):
    entry.write_text(ENTRY + "fit: {max_boxes: 8, split_gain: 0.95, links: {base: {max_boxes: 12}}}\n")
    spec = load_robot_entry(entry)
    assert (spec.fit.box_factor, spec.fit.max_boxes, spec.fit.split_gain) == (0.8, 8, 0.95)
    assert spec.fit.links == {"base": (12, 0.95)}  # a link's own rules, the robot's where not given
    assert robot_spec("g1").fit.links == {"torso_link": (12, 0.99)}
    # no fit section: the defaults, ARMAR-6's shipped rules
    assert (robot_spec("armar6").fit.max_boxes, robot_spec("armar6").fit.split_gain) == (3, 0.85)


def test_a_missing_urdf_of_an_entry_is_named(entry, tmp_path):
    (tmp_path / "stick.urdf").unlink()
    with pytest.raises(RobotModelError, match="stick.urdf' does not exist"):
        load_robot(str(entry))


def test_the_talos_entry_and_its_fitted_model_load():
    """TALOS comes in by its entry and `fit-collision talos` only (no code of its own)."""
    arms = {side: load_robot("talos", side) for side in ("right", "left")}
    assert all(arm.dof == 7 for arm in arms.values())
    model = load_collision_model(robot="talos", links=arms["right"].link_names)
    assert model.robot == "talos" and all(model.self_pairs(side) for side in arms)
    assert model.provenance["generated_by"].startswith("geodesic-transfer fit-collision")


@pytest.mark.slow
def test_a_talos_arm_transfers_strictly_with_only_its_entry(shared_data, tmp_path):
    """TALOS's right arm on the KIT reaching motion, from its entry and fitted model only: the
    strict variant (compact inverse barrier relative to M) has no violation and is certified.
    Some of its regions do not change to first order (u = 0) on the way, which once gave
    0 / 0 relative to M (NaN energy at the first iteration)."""
    out = tmp_path / "talos"
    motion = str(shared_data / "kit" / "take_book_from_shelf_right_arm_01.xml")
    args = ["--quiet", "transfer", motion, "--set", "robot.name=talos", "--variants", "kinetic,inv"]
    assert main([*args, "--no-record", "--out", str(out)]) == 0
    scores = json.loads((out / "scores.json").read_text())["variants"]
    inv = scores["inv"]
    assert inv["joint_limit_violation_pct"] == inv["self_collision_pct"] == inv["mesh_collision_pct"] == 0.0
    assert inv["certified"] is True
    assert scores["kinetic"]["length_kinetic"] == pytest.approx(4.51, abs=0.01)
    assert 1.0 <= inv["length_kinetic"] / scores["kinetic"]["length_kinetic"] < 1.1
