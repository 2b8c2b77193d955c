"""RunRecorder writes a valid .rrd whose entities, timelines and row counts read back right;
mesh loading/decimation; the matplotlib renderer."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from geodesic_transfer.errors import RecordingError
from geodesic_transfer.visualization.entities import (
    ENTITY_PATHS,
    ITERATION,
    MOTION_TIME,
    entity_path,
    rotation_to_quaternion,
)
from geodesic_transfer.visualization.meshes import decimate_mesh, load_link_meshes
from geodesic_transfer.visualization.replay import read_recording
from geodesic_transfer.visualization.rerun_log import RunRecorder, scores_markdown
from tests.visualization import (
    JOINTS,
    LINKS,
    N_ITER,
    T_STEPS,
    VARIANTS,
    link_transforms,
    tiny_meshes,
    write_synthetic_recording,
)

RERUN_BIN = Path(sys.executable).parent / "rerun"


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    return write_synthetic_recording(tmp_path_factory.mktemp("run"))


def _chunks(path: Path):
    from rerun.chunk import RrdReader

    return list(RrdReader(path).stream())


def test_file_is_saved_atomically(recording):
    assert recording.name == "recording.rrd" and recording.stat().st_size > 0
    assert [p.name for p in recording.parent.iterdir()] == ["recording.rrd"]  # no temp left


@pytest.mark.skipif(not RERUN_BIN.exists(), reason="rerun binary not in the venv")
def test_rrd_verify_accepts_the_file(recording):
    result = subprocess.run(
        [str(RERUN_BIN), "rrd", "verify", str(recording)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "verified without error" in result.stdout + result.stderr


def test_expected_entities_exist(recording):
    entities = read_recording(recording).entities
    expected = {
        ENTITY_PATHS["human_skeleton"],
        ENTITY_PATHS["human_hand_path"],
        ENTITY_PATHS["human_segment_boundaries"],
        ENTITY_PATHS["human_keyposes"],
        ENTITY_PATHS["mapping_keyposes_robot"],
        entity_path("mapping_ik", i=0),
        ENTITY_PATHS["obstacle_boxes"],
        ENTITY_PATHS["obstacle_spheres"],
        ENTITY_PATHS["obstacle_capsules"],
        ENTITY_PATHS["scores"],
        ENTITY_PATHS["status"],
    }
    for v in VARIANTS:
        expected |= {entity_path("robot_link", variant=v, link=link) for link in LINKS}
        expected |= {
            entity_path("robot_capsules", variant=v),
            entity_path("robot_link_capsules", variant=v, link="forearm"),
            entity_path("robot_hand_path", variant=v),
            entity_path("min_self_distance", variant=v),
            entity_path("min_obstacle_distance", variant=v),
            entity_path("barrier", variant=v, term="self"),
            entity_path("solver_energy", variant=v),
        }
        expected |= {entity_path("joint_margin", variant=v, joint=j) for j in JOINTS}
    missing = expected - set(entities)
    assert not missing, f"missing entities: {sorted(missing)}"


def test_timelines_and_row_counts(recording):
    summary = read_recording(recording)
    assert set(summary.timelines) == {MOTION_TIME, ITERATION}
    motion = summary.timelines[MOTION_TIME]
    assert motion.kind == "duration" and motion.num_steps == T_STEPS
    assert motion.start == 0.0 and motion.end == pytest.approx((T_STEPS - 1) * 0.1)
    assert summary.timelines[ITERATION].kind == "sequence"
    for v in VARIANTS:
        for k, link in enumerate(LINKS):
            info = summary.entities[entity_path("robot_link", variant=v, link=link)]
            # a link that never moves (the torso, k = 0) has one static pose, the others one per step
            steps = 0 if k == 0 else T_STEPS
            assert info.component_rows("Transform3D:translation", MOTION_TIME) == steps
            assert info.component_rows("Transform3D:quaternion", MOTION_TIME) == steps
            assert info.component_rows("Transform3D:translation") == (1 if k == 0 else 0), link
            assert info.component_rows("Mesh3D:vertex_positions") == 1  # static, once
        energy = summary.entities[entity_path("solver_energy", variant=v)]
        assert energy.rows == {ITERATION: N_ITER} and energy.frames == {ITERATION: N_ITER}
        d = summary.entities[entity_path("min_self_distance", variant=v)]
        assert d.component_rows("Scalars:scalars", MOTION_TIME) == T_STEPS
        caps = summary.entities[entity_path("robot_capsules", variant=v)]
        assert caps.frames[MOTION_TIME] == T_STEPS
    skeleton = summary.entities[ENTITY_PATHS["human_skeleton"]]
    assert skeleton.frames[MOTION_TIME] == T_STEPS
    assert skeleton.component_rows("LineStrips3D:strips", MOTION_TIME) == T_STEPS
    assert skeleton.component_rows("Points3D:positions", MOTION_TIME) == T_STEPS
    assert summary.variants == list(VARIANTS)


def test_transforms_read_back_through_the_sdk(recording):
    """The logged link poses come back (translation and quaternion) at the right times."""
    import pyarrow as pa

    path = "/" + entity_path("robot_link", variant="ours", link="forearm")
    chunks = [c for c in _chunks(recording) if c.entity_path == path and not c.is_static]
    batch = pa.Table.from_batches([c.to_record_batch() for c in chunks]).combine_chunks()
    times = batch.column(MOTION_TIME).to_numpy().astype("int64") / 1e9
    order = np.argsort(times)
    expected = link_transforms(np.arange(T_STEPS) * 0.1, phase=1)["forearm"]
    translation = np.stack(batch.column("Transform3D:translation").to_pylist())[order, 0]
    quaternion = np.stack(batch.column("Transform3D:quaternion").to_pylist())[order, 0]
    np.testing.assert_allclose(times[order], np.arange(T_STEPS) * 0.1, atol=1e-9)
    np.testing.assert_allclose(translation, expected[:, :3, 3], atol=1e-6)
    np.testing.assert_allclose(quaternion, rotation_to_quaternion(expected[:, :3, :3]), atol=1e-6)


def test_scores_and_status_documents(recording):
    chunks = {c.entity_path: c for c in _chunks(recording) if c.is_static}
    text = chunks["/scores"].to_record_batch().column("TextDocument:text").to_pylist()[0][0]
    assert "| variant | energy | collisions |" in text and "| ours | 1.2 | 0 |" in text
    status = chunks["/run/status"].to_record_batch().column("TextDocument:text").to_pylist()
    assert "complete" in status[0][0]


def test_aborted_run_still_saves_a_valid_recording(tmp_path):
    with pytest.raises(ValueError, match="boom"), RunRecorder(tmp_path) as rec:
        rec.log_solver_energy("ours", [3.0, 2.0, 1.0])
        raise ValueError("boom")
    summary = read_recording(tmp_path)
    assert summary.entities["solver/ours/energy"].rows == {ITERATION: 3}
    assert [p.name for p in tmp_path.iterdir()] == ["recording.rrd"]


def test_disabled_recorder_writes_nothing(tmp_path):
    rec = RunRecorder(tmp_path, enabled=False)
    rec.log_robot_trajectory("ours", [0.0], {"a": np.eye(4)[None]})
    assert rec.close() is None and not any(tmp_path.iterdir())
    assert RunRecorder(None).close() is None


def test_bad_input_raises_clear_errors(tmp_path):
    with RunRecorder(tmp_path) as rec:
        with pytest.raises(RecordingError, match=r"trailing shape \(4, 4\)"):
            rec.log_robot_trajectory("v", np.arange(3.0), {"a": np.zeros((3, 3, 3))})
        with pytest.raises(RecordingError, match="times has 2 entries but the data has 3 time steps"):
            rec.log_robot_trajectory("v", [0.0, 1.0], {"a": np.tile(np.eye(4), (3, 1, 1))})
        with pytest.raises(RecordingError, match="NaN"):
            rec.log_min_self_distance("v", [0.0, 1.0], [0.1, np.nan])
        with pytest.raises(RecordingError, match="unknown entity-path key"):
            entity_path("nope")
    with pytest.raises(RecordingError, match="already closed"):
        rec.log_solver_energy("v", [1.0])


def test_rotation_to_quaternion_matches_known_rotations():
    half = np.sqrt(0.5)
    Rz90 = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    Rx180 = np.diag([1.0, -1.0, -1.0])
    q = rotation_to_quaternion(np.stack([np.eye(3), Rz90, Rx180]))
    np.testing.assert_allclose(q[0], [0, 0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(q[1], [0, 0, half, half], atol=1e-12)
    np.testing.assert_allclose(np.abs(q[2]), [1, 0, 0, 0], atol=1e-12)
    # 180 degrees about axes that are not coordinate axes, and near it (scipy as the oracle)
    from scipy.spatial.transform import Rotation

    axes = np.random.default_rng(0).normal(size=(500, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    for angle in (np.pi, np.pi - 1e-7, 2.0, 1e-9):
        R = Rotation.from_rotvec(angle * axes).as_matrix()
        back = Rotation.from_quat(rotation_to_quaternion(R)).as_matrix()
        assert np.abs(back - R).max() < 1e-12, angle


def test_variants_have_the_plots_colours(tmp_path):
    from geodesic_transfer.evaluation.style import STYLE
    from geodesic_transfer.visualization.rerun_log import RunRecorder

    with RunRecorder(tmp_path, enabled=False) as rec:
        for name, style in STYLE.items():
            h = style["color"]
            assert rec.variant_color(name) == (int(h[1:3], 16), int(h[3:5], 16), int(h[5:7], 16), 255)
        assert rec.variant_color("mine") != rec.variant_color("inv")
        assert rec.variant_color("mine") == (0x2C, 0xA0, 0x2C, 255)  # the plots' first other colour
        assert rec.variant_color("yours") == (0x17, 0xBE, 0xCF, 255)  # and the next one


def test_decimate_mesh_respects_the_face_budget():
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=4)  # 5120 faces
    v, f, _ = decimate_mesh(sphere.vertices, sphere.faces, 500)
    assert 250 <= len(f) <= 500 and f.max() < len(v)
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0, atol=0.1)  # still a unit sphere


def test_load_link_meshes_from_files(tmp_path, monkeypatch):
    import trimesh

    monkeypatch.setenv("GEODESIC_TRANSFER_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "ball.stl"
    trimesh.creation.icosphere(subdivisions=3).export(path)  # 1280 faces, radius 1
    T = np.eye(4)
    T[:3, 3] = (0.0, 0.0, 1.0)
    meshes = load_link_meshes(
        [
            ("hand", str(path), (0.1, 0.1, 0.1), T, (1.0, 0.0, 0.0, 1.0)),
            ("hand", ("box", (0.1, 0.1, 0.1)), (1, 1, 1), np.eye(4), (0.0, 0.0, 1.0, 1.0)),
        ],
        max_faces_per_link=400,
    )
    mesh = meshes["hand"]
    assert mesh.num_faces <= 400 + 12
    assert mesh.color.shape == (len(mesh.vertices), 4)  # two colours -> per vertex
    assert mesh.vertices[:, 2].max() == pytest.approx(1.1, abs=0.01)
    assert any((tmp_path / "cache").glob("*.npz"))
    with pytest.raises(RecordingError, match="does not exist"):
        load_link_meshes([("a", str(tmp_path / "nope.stl"), (1, 1, 1), np.eye(4), None)])


def test_scores_markdown_table():
    md = scores_markdown({"a": {"x": 1.23456, "ok": True}, "b": {"x": 2, "y": "-"}})
    assert "| variant | x | ok | y |" in md
    assert "| a | 1.23456 | yes |  |" in md and "| b | 2 |  | - |" in md  # six significant digits


def test_render_robot_png(tmp_path):
    from PIL import Image

    from geodesic_transfer.visualization.render import render_robot_png

    times = np.linspace(0, 1, 5)
    tfs = link_transforms(times)
    configs = [{k: v[0] for k, v in tfs.items()}, {k: v[-1] for k, v in tfs.items()}]
    out = render_robot_png(
        tmp_path / "robot.png",
        tiny_meshes(),
        configs,
        capsules={"forearm": [((0, 0, 0), (0, 0, 0.2), 0.04)]},
        hand_paths={"robot": tfs["forearm"][:, :3, 3]},
        obstacles={
            "boxes": [((0.6, 0.0, 0.8), (0.1, 0.1, 0.02), None)],
            "spheres": [((0.4, 0.3, 1.1), 0.05)],
        },
        title="test",
        panel_titles=["A", "B"],
        size=(640, 360),
    )
    assert out.stat().st_size > 5000
    with Image.open(out) as image:
        assert image.size == (640, 360)
        pixels = np.asarray(image.convert("RGB"))
    assert pixels.std() > 5  # something was drawn on the white background


def test_the_layout_queries_name_logged_paths(recording):
    """Rerun 0.41's view queries take a trailing /** only (a * inside a path matches
    nothing): every query is a literal path that matches logged entities, the metric plots
    list each variant, and each text view shows one document (two in one view is an error)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(recording)
    queries, origins = {}, {}
    for store in reader.blueprints():
        for chunk in reader.stream(store=store):
            batch = chunk.to_record_batch()
            view = chunk.entity_path.removesuffix("/ViewContents")
            if "ViewContents:query" in batch.schema.names:
                queries[view] = batch.column("ViewContents:query").to_pylist()[-1]
            if "ViewBlueprint:display_name" in batch.schema.names:
                name = batch.column("ViewBlueprint:display_name").to_pylist()[-1][0]
                origins[name] = (view, batch.column("ViewBlueprint:space_origin").to_pylist()[-1][0])
    logged = ["/" + e for e in read_recording(recording).entities]
    for items in queries.values():
        for item in items:
            path = item.removeprefix("+ ").removesuffix("/**")
            assert "*" not in path, item
            if not path.startswith("$origin"):
                assert any(e == path or e.startswith(path + "/") for e in logged), item
    for name in ("smallest distances [m]", "joint-limit margins [rad]", "barrier values"):
        listed = queries[origins[name][0]]
        assert all(any(f"/metric/{v}/" in q for q in listed) for v in VARIANTS), name
    assert origins["scores"][1] == "/scores" and origins["run status"][1] == "/run/status"


def test_executable_trajectory_has_its_own_timeline(tmp_path):
    """The same robot entities carry the human timing on motion_time and the executable
    trajectory (longer, at its own steps) on executable_time, with its limit ratios."""
    from geodesic_transfer.visualization.entities import EXECUTABLE_TIME

    human, executable = np.arange(T_STEPS) * 0.1, np.arange(2 * T_STEPS) * 0.1
    with RunRecorder(tmp_path, recording_name="timing") as rec:
        rec.log_robot_trajectory("ours", human, link_transforms(human, phase=1))
        rec.log_robot_trajectory("ours", executable, link_transforms(executable / 2, phase=1), timeline=EXECUTABLE_TIME)
        rec.log_timing("ours", executable, {"velocity_ratio": np.linspace(0.0, 1.0, 2 * T_STEPS)})
    summary = read_recording(tmp_path / "recording.rrd")
    assert summary.timelines[EXECUTABLE_TIME].num_steps == 2 * T_STEPS
    assert summary.timelines[EXECUTABLE_TIME].end == pytest.approx((2 * T_STEPS - 1) * 0.1)
    link = summary.entities[entity_path("robot_link", variant="ours", link="forearm")]
    assert link.component_rows("Transform3D:translation", MOTION_TIME) == T_STEPS
    assert link.component_rows("Transform3D:translation", EXECUTABLE_TIME) == 2 * T_STEPS
    ratio = summary.entities[entity_path("timing", variant="ours", name="velocity_ratio")]
    assert ratio.component_rows("Scalars:scalars", EXECUTABLE_TIME) == 2 * T_STEPS
