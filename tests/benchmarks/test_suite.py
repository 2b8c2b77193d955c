"""The timing suite of ``geodesic-transfer benchmark``: what it reports per scene."""

import json

import pytest

from geodesic_transfer.benchmarks.suite import time_scene
from geodesic_transfer.cli import main


def test_time_scene_reports_geodesics_times_and_memory():
    report = time_scene("arms_crossing", repeats=2)
    assert report["geodesics"] == 1 and report["repeats"] == 2
    assert set(report["variant_seconds_median"]) == {"kinetic", "exp", "inv"}
    assert all(t > 0 for t in report["variant_seconds_median"].values())
    assert report["transfer_seconds_median"] >= max(report["variant_seconds_median"].values())
    assert report["peak_rss_mb"] > 50


@pytest.mark.slow
def test_benchmark_command_writes_the_suite_as_json(tmp_path):
    out = tmp_path / "bench.json"
    assert main(["--quiet", "benchmark", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert {"robot", "geodesic", "scenes", "targets", "targets_met"} <= set(report)
    scenes = report["scenes"]
    assert set(scenes) == {"table", "arms_crossing", "reaching"}
    reaching = scenes["reaching"]
    assert reaching["geodesics"] == 13
    for v, t in reaching["variant_seconds_median"].items():  # the time per geodesic is a 13th
        assert reaching["seconds_per_geodesic_median"][v] == pytest.approx(t / 13, abs=1e-4)
    assert set(scenes["table"]["variant_seconds_median"]) == {"kinetic", "exp", "inv", "collision_ik"}
    assert set(report["targets_met"]["table_per_variant"]) == set(scenes["table"]["variant_seconds_median"])
    assert isinstance(report["targets_met"]["reaching_transfer_all_variants"], bool)
    assert report["geodesic"]["single"]["success"] == report["geodesic"]["single"]["problems"]
