"""The timing suite of ``geodesic-transfer benchmark``: what it reports per scene."""

import json
from pathlib import Path

import pytest

from geodesic_transfer.benchmarks.suite import time_scene
from geodesic_transfer.cli import main


def _kernel_peak_rss_mb() -> float:
    """The process's peak resident set from the kernel's own record (VmHWM), in MiB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmHWM line in /proc/self/status")


def test_time_scene_reports_geodesics_times_and_memory():
    if not Path("/proc/self/status").exists():
        pytest.skip("the peak-memory cross-check reads Linux's /proc/self/status")
    import numpy as np

    big = np.ones(100_000_000)  # 763 MiB before the scene: not the scene's peak
    del big
    before = _kernel_peak_rss_mb()
    report = time_scene("arms_crossing", repeats=2)
    after = _kernel_peak_rss_mb()
    assert report["geodesics"] == 1 and report["repeats"] == 2
    assert set(report["variant_seconds_median"]) == {"kinetic", "exp", "inv_paper", "inv"}
    assert all(t > 0 for t in report["variant_seconds_median"].values())
    assert report["transfer_seconds_median"] >= max(report["variant_seconds_median"].values())
    # the scene's own peak: the kernel's record restarted for the scene, so far below the
    # 763 MiB array allocated before it (the scene itself peaks about 80 MiB above the
    # process's size when run alone, measured), and the record can only grow up to the read
    # right after the scene (a background thread may allocate a little in between)
    assert report["peak_rss_scope"] == "scene"
    assert after - 5.0 <= report["peak_rss_mb"] <= after + 0.05  # rounded to 0.1 MiB
    assert report["peak_rss_mb"] < before - 500


@pytest.mark.slow
# reaching's first two key poses are moved out of self-collision at 9 and 13 mm hand error
@pytest.mark.filterwarnings("ignore:key configuration.*moved out of collision:UserWarning")
def test_benchmark_command_writes_the_suite_as_json(tmp_path):
    out = tmp_path / "bench.json"
    assert main(["--quiet", "benchmark", "--quick", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert {"robot", "geodesic", "scenes", "targets", "targets_met", "sensitivity", "speed"} <= set(report)
    assert report["speed"]["reference"]["project_certified"] == report["speed"]["reference"]["problems"]
    scenes = report["scenes"]
    assert set(scenes) == {"table", "arms_crossing", "reaching"}
    reaching = scenes["reaching"]
    assert reaching["geodesics"] == 13
    for v, t in reaching["variant_seconds_median"].items():  # the time per geodesic is a 13th
        assert reaching["seconds_per_geodesic_median"][v] == pytest.approx(t / 13, abs=1e-4)
    assert set(scenes["table"]["variant_seconds_median"]) == {"kinetic", "exp", "inv_paper", "inv", "collision_ik"}
    assert set(report["targets_met"]["table_per_variant"]) == set(scenes["table"]["variant_seconds_median"])
    assert isinstance(report["targets_met"]["reaching_transfer_all_variants"], bool)
    assert report["geodesic"]["single"]["success"] == report["geodesic"]["single"]["problems"]


def test_energy_spread_reports_each_initial_guess():
    """The arms-crossing paper-setting geodesic from two initial perturbations: every run
    certified, the summary equals the runs, and l_M equals the scores' trapezoid rule on the
    same spline."""
    from geodesic_transfer.benchmarks.sensitivity import energy_spread, kinetic_length
    from geodesic_transfer.errors import ConfigFileError

    report = energy_spread("arms_crossing", "inv_paper", perturbations=(1e-3, 2e-3))
    runs = report["runs"]
    assert [r["initial_perturbation"] for r in runs] == [1e-3, 2e-3]
    assert all(r["certified"] and r["energy"] > 0 and r["length_kinetic"] > 0 for r in runs)
    energies = sorted(r["energy"] for r in runs)
    assert (report["energy_min"], report["energy_max"]) == (energies[0], energies[-1])
    assert report["energy_median"] == pytest.approx(sum(energies) / 2)
    assert report["initial_guess"] == [] and runs[0]["initial_guess_seconds"] == 0
    # the table's inverse barrier continues from the M geodesic, solved first from the same guess
    table = energy_spread("table", "inv", perturbations=(1e-3,))
    assert table["initial_guess"] == ["kinetic"] and table["runs"][0]["initial_guess_seconds"] > 0
    assert table["runs"][0]["certified"]
    with pytest.raises(ConfigFileError, match="no geodesic variant 'collision_ik'"):
        energy_spread("table", "collision_ik", perturbations=(1e-3,))
    with pytest.raises(ConfigFileError, match="single-geodesic scene"):
        energy_spread("reaching", "inv", perturbations=(1e-3,))

    import torch

    from geodesic_transfer.evaluation.scores import Trajectory, score_trajectory
    from geodesic_transfer.geodesics.bvp import solve_geodesic
    from geodesic_transfer.metrics import KineticEnergyMetric
    from geodesic_transfer.robot import load_robot
    from geodesic_transfer.scene import Scene

    arm = load_robot("armar6", "right")
    solution = solve_geodesic(KineticEnergyMetric(arm), arm.lower + 0.3, arm.upper - 0.4)
    t = torch.linspace(0.0, 1.0, 2001, dtype=torch.float64)
    path = Trajectory(t, solution.spline.positions(t)[0], solution.spline.velocities(t)[0])
    scores, _ = score_trajectory(path, Scene(arm))
    assert kinetic_length(arm, solution) == pytest.approx(scores["length_kinetic"], abs=1e-4)


def test_the_table_target_counts_the_variants_a_variant_continues_from():
    from geodesic_transfer.benchmarks.suite import _with_initial_guess

    seconds = {"kinetic": 0.04, "inv": 0.9, "compact": 2.0, "exp": 0.7}
    with_sources = _with_initial_guess(seconds, {"inv": "kinetic", "compact": "inv"})
    assert with_sources == {"kinetic": 0.04, "inv": 0.94, "compact": 2.94, "exp": 0.7}
