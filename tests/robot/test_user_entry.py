"""A user's own robot entry, given by path as ``robot.name``: registered under its own name,
with its own collision model, and transferred like a shipped robot (README, "Your own robot")."""

from __future__ import annotations

import json

import pytest

from geodesic_transfer.config.experiment import robot_name
from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.resources import data_file, shipped_robot_entries
from geodesic_transfer.robot.registry import ROBOTS, has_collision_model, register_robot


def _user_entry(tmp_path, name: str, collision: bool = True):
    """The shipped G1 entry under another name, with a copy of its collision model as the
    user's own fitted file (robot: the new name)."""
    text = shipped_robot_entries()["g1"].read_text().replace("name: g1", f"name: {name}", 1)
    lines = [line for line in text.splitlines() if not line.startswith("collision:")]
    if collision:
        model = json.loads(data_file("g1_collision.json").read_text())
        model["robot"] = name
        (tmp_path / f"{name}_collision.json").write_text(json.dumps(model))
        lines.append(f"collision: {name}_collision.json")
    entry = tmp_path / f"{name}.yaml"
    entry.write_text("\n".join(lines) + "\n")
    return entry


def test_an_entry_path_registers_under_its_name(tmp_path):
    entry = _user_entry(tmp_path, "my_g1")
    try:
        assert robot_name(str(entry)) == "my_g1" and "my_g1" in ROBOTS and has_collision_model("my_g1")
        assert register_robot(entry) == "my_g1"  # the same file again: nothing changes
        (tmp_path / "other").mkdir()
        other = _user_entry(tmp_path / "other", "my_g1", collision=False)  # another robot, same name
        with pytest.raises(ConfigFileError, match="robot.name: .*'my_g1' is already a known robot"):
            robot_name(str(other))
        with pytest.raises(ConfigFileError, match="robot.name: robot entry 'nope.yaml' does not exist"):
            robot_name("nope.yaml")
        assert robot_name("armar6") == "armar6"
    finally:
        ROBOTS.pop("my_g1", None)


@pytest.mark.slow
@pytest.mark.realdata
def test_transfer_with_a_user_entry(tmp_path, shared_data, monkeypatch):
    from geodesic_transfer.cli import main

    entry = _user_entry(tmp_path, "my_robot")
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    try:
        args = ["--quiet", "transfer", str(shared_data / "kit" / "hand_to_mouth_right_arm_01.xml")]
        args += ["--set", f"robot.name={entry.name}", "--variants", "kinetic,inv", "--no-record", "--out", str(out)]
        assert main(args) == 0
    finally:
        ROBOTS.pop("my_robot", None)
    scores = json.loads((out / "scores.json").read_text())["variants"]["inv"]
    assert scores["certified"] and scores["self_collision_pct"] == 0 and scores["joint_limit_violation_pct"] == 0
