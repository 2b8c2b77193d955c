"""Every robot entry's recording draws its robot: the URDF's visual meshes (a link without
visual elements: its collision geometry), posed along each variant's trajectory."""

from __future__ import annotations

import pytest
import yaml

from geodesic_transfer.cli import main
from geodesic_transfer.robot import load_robot
from geodesic_transfer.visualization.meshes import robot_link_meshes
from geodesic_transfer.visualization.replay import read_recording


def test_armar6_is_drawn_from_its_visual_meshes_alone():
    arm = load_robot("armar6", "right")
    meshes = robot_link_meshes(arm)
    assert set(meshes) == {n for n, link in arm.urdf.links.items() if link.visuals} and len(meshes) == 25


def test_a_g1_recording_holds_the_g1_meshes_on_every_link_it_poses(tmp_path):
    pytest.importorskip("rerun")
    raw = {
        "name": "g1_line",
        "robot": {"name": "g1", "arm": "right"},
        "scene": {
            "start": {"joints": [0.0, -0.25, 0.0, 0.0, 0.0, 0.0, 0.0]},
            "goal": {"joints": [-0.6, -0.4, 0.2, 0.5, 0.0, 0.2, 0.0]},
            "duration": 1.0,
        },
        "variants": {"kinetic": {"metric": "kinetic"}},
        "evaluation": {"mesh_check": False},
    }
    (tmp_path / "g1.yaml").write_text(yaml.safe_dump(raw))
    out = tmp_path / "run"
    assert main(["--quiet", "experiment", str(tmp_path / "g1.yaml"), "--out", str(out)]) == 0
    summary = read_recording(out / "recording.rrd")
    urdf = load_robot("g1", "right").urdf
    drawn = {
        path.rsplit("/", 1)[1]
        for path, info in summary.entities.items()
        if path.startswith("robot/kinetic/links/") and "Mesh3D" in info.archetypes
    }
    assert {"right_elbow_link", "right_rubber_hand", "torso_link", "left_elbow_link", "head_link"} <= drawn
    assert drawn == {n for n, link in urdf.links.items() if link.visuals or link.collisions}
    hand = summary.entities["robot/kinetic/links/right_rubber_hand"]
    assert {"Mesh3D", "Transform3D"} <= set(hand.archetypes) and hand.frames["motion_time"] > 2


def test_render_names_the_robot_of_the_run(tmp_path):
    from geodesic_transfer.pipeline.render_run import robot_title

    assert robot_title("armar6") == "KIT ARMAR-6 humanoid" and robot_title("g1") == "Unitree G1 humanoid"
