"""The G1's shipped configs (configs/g1/): each loads, and `reproduce --robot g1` finds them."""

from __future__ import annotations

import pytest

from geodesic_transfer.config.loading import load_experiment_file
from geodesic_transfer.errors import GeodesicTransferError
from geodesic_transfer.pipeline.reproduce import EXPERIMENTS, robot_experiments
from geodesic_transfer.resources import config_file, config_name, shipped_config


def test_g1_configs_are_found_by_reproduce():
    found = robot_experiments("g1")
    assert {"reaching", "hand_to_mouth", "waving_short", "waving_long", "table", "arms_crossing"} <= set(found)
    assert set(found) <= set(EXPERIMENTS)
    assert robot_experiments("armar6") == {n: n for n in EXPERIMENTS}
    with pytest.raises(GeodesicTransferError, match="no shipped experiment configs"):
        robot_experiments("panda")


@pytest.mark.parametrize("name", sorted(robot_experiments("g1").values()))
def test_every_g1_config_loads(name, tmp_path):
    path = config_file(name)
    assert path == shipped_config(name) and config_name(path) == name
    config = load_experiment_file(path, data_dir=tmp_path)  # motion files are checked when run
    assert config.robot.name == "g1" and config.name == "g1_" + name.split("/")[1]


@pytest.mark.parametrize(
    ("name", "crossed"), [("table", "obstacle_collision_pct"), ("arms_crossing", "self_collision_pct")]
)
def test_the_g1_scenes_are_feasible_for_the_strict_variant(name, crossed, tmp_path):
    """The G1's table and arms-crossing scenes: M's geodesic runs through the tabletop / the
    other arm, the strict variant continued from it has no violation and is certified."""
    import json

    import yaml

    from geodesic_transfer.cli import main

    raw = yaml.safe_load(shipped_config(f"g1/{name}").read_text())
    raw["variants"] = {k: raw["variants"][k] for k in ("kinetic", "inv")}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    assert main(["--quiet", "experiment", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "o"), "--no-record"]) == 0
    scores = json.loads((tmp_path / "o" / "scores.json").read_text())["variants"]
    assert scores["kinetic"][crossed] > 30.0
    inv = scores["inv"]
    for key in ("joint_limit_violation_pct", "self_collision_pct", "obstacle_collision_pct", "mesh_collision_pct"):
        assert inv[key] == 0.0, key
    assert inv["certified"] is True and inv["length_ratio_to_kinetic"] < 2.0
