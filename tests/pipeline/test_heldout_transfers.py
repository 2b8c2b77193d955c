"""Recordings that no shipped config uses, transferred with the default strict variant: it
avoids every region (certified) and keeps to M's geodesics where M itself is free."""

import json

import pytest

from geodesic_transfer.cli import main

HELD_OUT = ("take_book_from_shelf_right_arm_02", "take_book_from_shelf_right_arm_03", "hand_to_mouth_right_arm_02")


@pytest.mark.slow
@pytest.mark.realdata
@pytest.mark.parametrize("stem", HELD_OUT)
def test_default_strict_transfer_of_a_held_out_recording_keeps_to_m(shared_data, tmp_path, stem):
    out = tmp_path / stem
    code = main(
        [
            "-q",
            "transfer",
            str(shared_data / "kit" / f"{stem}.xml"),
            "--arm",
            "right",
            "--variants",
            "kinetic,inv",
            "--out",
            str(out),
            "--no-record",
        ]
    )
    assert code == 0
    inv = json.loads((out / "scores.json").read_text())["variants"]["inv"]
    assert inv["certified"] is True
    assert inv["joint_limit_violation_pct"] == 0 and inv["self_collision_pct"] == 0
    assert inv["obstacle_collision_pct"] == 0
    assert inv["length_ratio_to_kinetic"] <= 1.05
    assert inv["hand_deviation_ratio_to_kinetic"] <= 1.3
    assert inv["joint_deviation_from_kinetic_rad"] <= 0.05
