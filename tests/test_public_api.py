"""The public API: ``examples/library.py`` runs on it alone and prints sane numbers, every
name of ``geodesic_transfer.__all__`` resolves, and importing the package stays light."""

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import geodesic_transfer

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "library.py"


def _run(code: list[str] | str, timeout: float = 120) -> str:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    args = [sys.executable, *code] if isinstance(code, list) else [sys.executable, "-c", code]
    done = subprocess.run(args, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_the_library_example_uses_only_the_public_api():
    imports = re.findall(r"^(?:from|import) ([\w.]+)", EXAMPLE.read_text(), re.M)
    assert set(imports) == {"torch", "geodesic_transfer"}
    assert len(EXAMPLE.read_text().splitlines()) < 40


def test_the_library_example_runs_and_prints_sane_numbers():
    out = _run([str(EXAMPLE)])
    values = dict(line.split(": ", 1) for line in out.strip().splitlines())
    assert values["certified"] == "True"
    length = float(values["length under M"])
    assert math.isfinite(length) and length > 0
    assert 0 < float(values["min clearance arm-table (m)"]) < 0.5
    assert 0 < float(values["min clearance hand-table, world frame (m)"]) < 1.0
    # the table config's IK targets of these joint vectors: world (0.65, -0.30, 0.62) and (0.62, -0.25, 1.02) m
    ends = values["hand start -> goal, world frame (m)"].split("->")
    start, goal = ([float(v) for v in part.strip(" []").split()] for part in ends)
    assert all(abs(a - b) < 0.02 for a, b in zip(start, [0.65, -0.30, 0.62], strict=True))
    assert all(abs(a - b) < 0.02 for a, b in zip(goal, [0.62, -0.25, 1.02], strict=True))


def test_every_public_name_resolves():
    assert len(set(geodesic_transfer.__all__)) == len(geodesic_transfer.__all__)
    for name in geodesic_transfer.__all__:
        assert getattr(geodesic_transfer, name) is not None, name
    assert set(geodesic_transfer.__all__) <= set(dir(geodesic_transfer))
    assert issubclass(geodesic_transfer.SolverError, geodesic_transfer.GeodesicTransferError)


def test_an_unknown_name_is_an_attribute_error():
    try:
        geodesic_transfer.solve_geodesics  # noqa: B018
    except AttributeError as error:
        assert "solve_geodesics" in str(error)
    else:
        raise AssertionError("expected AttributeError")


def test_importing_the_package_is_light():
    out = _run(
        "import sys, geodesic_transfer; print('torch' in sys.modules); "
        "from geodesic_transfer import load_robot, solve_geodesic, transfer_motion, run_experiment; "
        "print('ray' in sys.modules)"
    )  # rerun comes with the pipeline (its run directories hold a recording); ray only with `batch`
    assert out.split() == ["False", "False"]


@pytest.mark.slow
def test_transfer_motion_is_the_transfer_command_as_a_function(tmp_path):
    """The synthetic reach motion (shipped in data/), its M variant only: one run directory
    with the scores it returns."""
    outcome = geodesic_transfer.transfer_motion("synthetic_reach.xml", tmp_path, variants="kinetic")
    assert outcome.code == 0 and list(outcome.scores) == [""]
    assert list(outcome.scores[""]["variants"]) == ["kinetic"]
    assert (tmp_path / "scores.json").is_file() and not (tmp_path / "recording.rrd").exists()
