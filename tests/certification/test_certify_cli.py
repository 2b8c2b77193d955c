"""`geodesic-transfer certify`: our own outputs, a straight line through the table, a
hand-written csv from another planner, and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from geodesic_transfer.cli import main
from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.config.strict import load_yaml
from geodesic_transfer.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_SOLVER_FAILURE
from geodesic_transfer.pipeline.experiment import run_experiment
from geodesic_transfer.pipeline.outputs import write_outputs
from geodesic_transfer.resources import CONFIG_DIR

TABLE = CONFIG_DIR / "table.yaml"
JOINTS = [f"arm_{j}_joint_r1" for j in ("t12", "t23", "t34", "t45", "t56", "t67", "t78", "t8")]


def _table_ends():
    scene = load_yaml(TABLE)["scene"]
    return np.array(scene["start"]["joints"]), np.array(scene["goal"]["joints"])


def _write_csv(path: Path, times, q, names=JOINTS, time_header="time") -> Path:
    lines = [",".join([time_header, *names])]
    lines += [",".join(str(v) for v in (t, *row)) for t, row in zip(times, q, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("geometry", ["capsule", "mesh"])
def test_straight_line_through_the_table_fails_with_the_interval_named(tmp_path, capsys, geometry):
    start, goal = _table_ends()
    s = np.linspace(0.0, 1.0, 41)
    path = _write_csv(tmp_path / "line.csv", 2.0 * s, start + s[:, None] * (goal - start))
    args = ["certify", str(path), "--robot", "armar6", "--scene", str(TABLE), "--geometry", geometry]
    assert main(args) == EXIT_SOLVER_FAILURE
    out = capsys.readouterr().out
    assert f"NOT certified ({geometry} geometry" in out
    assert "obstacle[0] (obstacle): inside the region" in out and "in the interval between samples" in out


def test_hand_written_external_csv(tmp_path, capsys):
    """A planner's csv: its own time header, the joints in another order, 4 way points."""
    start, _ = _table_ends()
    order = JOINTS[::-1]
    rows = [start + np.eye(8)[7] * delta for delta in (0.0, 0.1, 0.25, 0.4)]  # the wrist turns
    text = "time_from_start," + ",".join(order) + "\n"
    for k, row in enumerate(rows):
        text += f"{0.1 * k:.1f}," + ",".join(f"{row[JOINTS.index(n)]:.6f}" for n in order) + "\n"
    path = tmp_path / "moveit.csv"
    path.write_text(text)
    assert main(["certify", str(path), "--robot", "armar6", "--arm", "right", "--scene", str(TABLE)]) == EXIT_OK
    out = capsys.readouterr().out
    assert "proven free between samples" in out and "4 samples" in out


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda names, q: (["arm_t99_joint_r1", *names[1:]], q), "unknown joint column(s) arm_t99_joint_r1"),
        (lambda names, q: (names[:-1], q[:, :-1]), "7 joint columns, the arm has 8 joints (missing: arm_t8_joint_r1)"),
        (lambda names, q: (names, np.where(np.arange(8) == 3, np.nan, q)), "non-finite arm_t45_joint_r1"),
    ],
)
def test_bad_trajectory_files_are_bad_input(tmp_path, capsys, edit, message):
    start, goal = _table_ends()
    names, q = edit(JOINTS, np.stack([start, goal]))
    path = _write_csv(tmp_path / "bad.csv", [0.0, 1.0], q, names)
    assert main(["certify", str(path)]) == EXIT_BAD_INPUT
    assert message in capsys.readouterr().err


def test_certify_agrees_with_the_solver_on_our_own_outputs(tmp_path, capsys):
    data = load_yaml(TABLE)
    data["evaluation"] = {"mesh_check": False}
    data["variants"] = {k: v for k, v in data["variants"].items() if k in ("kinetic", "inv")}
    result = run_experiment(load_experiment(data), log=lambda m: None)
    write_outputs(result, tmp_path)
    for name, variant in result.variants.items():
        for suffix in (".npz", ".csv"):
            path = tmp_path / f"trajectory_{name}{suffix}"
            code = main(["certify", str(path), "--scene", str(TABLE)])
            # inv: certified by the solver and by certify; kinetic: goes through the table
            free = variant.scores["certified"] if name == "inv" else variant.scores["obstacle_collision_pct"] == 0
            assert code == (EXIT_OK if free else EXIT_SOLVER_FAILURE), (name, suffix, capsys.readouterr().out)
    assert (
        result.variants["inv"].scores["certified"] and result.variants["kinetic"].scores["obstacle_collision_pct"] > 0
    )


def test_scene_file_json_output_and_the_other_arms_columns(tmp_path, capsys):
    """A plain scene file (obstacles, held arm), --json, and a left-arm csv given to --arm right."""
    import json

    start, _ = _table_ends()
    path = _write_csv(tmp_path / "still.csv", [0.0, 0.5], np.stack([start, start]))
    scene = tmp_path / "scene.yaml"
    scene.write_text(
        "obstacles:\n  - {type: sphere, center: [0.2, -0.6, 1.6], radius: 0.05, name: lamp}\n"
        "other_arm: [0, 0, 0, 0, 0, 0, 0, 0]\n"
    )
    assert main(["certify", str(path), "--scene", str(scene), "--json"]) == EXIT_OK
    report = json.loads(capsys.readouterr().out)
    assert report["proven"] and report["samples"] == 2 and report["clearance"]["obstacle"] > 0
    assert report["findings"] == [] and report["regions"] == 169 + 9  # 9 links against the lamp
    (tmp_path / "bad_scene.yaml").write_text("obstacle: []\n")
    assert main(["certify", str(path), "--scene", str(tmp_path / "bad_scene.yaml")]) == EXIT_BAD_INPUT
    assert "unknown key(s) obstacle" in capsys.readouterr().err
    left = _write_csv(tmp_path / "left.csv", [0.0, 1.0], np.zeros((2, 8)), [n.replace("_r1", "_r0") for n in JOINTS])
    assert main(["certify", str(left), "--arm", "right"]) == EXIT_BAD_INPUT
    assert "pass --arm left" in capsys.readouterr().err
    assert main(["certify", str(left), "--arm", "left"]) == EXIT_OK


def test_experiment_certify_section_is_strict():
    data = load_yaml(TABLE)
    data["certify"] = {"geometry": "triangles"}
    with pytest.raises(Exception, match="certify.geometry"):
        load_experiment(data)
    data["certify"] = {"geometry": "mesh"}
    assert load_experiment(data).certify.geometry == "mesh"
