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
