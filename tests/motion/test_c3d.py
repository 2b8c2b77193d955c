"""Tests of the C3D marker reader: synthetic files written with ezc3d and the real KIT C3D files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from geodesic_transfer.errors import MotionError
from geodesic_transfer.motion import MarkerTrajectories, load_c3d_markers, load_motion

ezc3d = pytest.importorskip("ezc3d")


def write_c3d(path: Path, labels, positions_tnx3, *, units="mm", rate=100.0, residuals=None):
    """Write a small SYNTHETIC C3D file: positions (T, N, 3) in ``units``."""
    pos = np.asarray(positions_tnx3, dtype=np.float64)
    T, N, _ = pos.shape
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    if units is not None:
        c["parameters"]["POINT"]["UNITS"]["value"] = [units]
    pts = np.ones((4, N, T))
    pts[:3] = pos.transpose(2, 1, 0)
    c["data"]["points"] = pts
    res = np.zeros((1, N, T)) if residuals is None else np.asarray(residuals, float)[None]
    c["data"]["meta_points"]["residuals"] = res
    c["data"]["meta_points"]["camera_masks"] = np.zeros((7, N, T), dtype=bool)
    c.write(str(path))
    return path


def _ramp(T=6, N=3):
    t = np.arange(T, dtype=float)[:, None, None]
    base = np.array([[100.0, 200.0, 300.0], [400.0, 500.0, 600.0], [-50.0, 20.0, 1000.0]])[:N]
    return base[None] + t * np.array([1.0, 2.0, 3.0])


@pytest.mark.parametrize(("units", "factor"), [("mm", 1e-3), ("cm", 1e-2), ("m", 1.0)])
def test_synthetic_units_are_converted_to_metres(tmp_path, units, factor):
    pos = _ramp()
    p = write_c3d(tmp_path / f"syn_{units}.c3d", ["A", "B", "C"], pos, units=units, rate=50.0)
    m = load_c3d_markers(p)
    assert isinstance(m, MarkerTrajectories)
    assert m.names == ("A", "B", "C")
    assert m.positions.shape == (6, 3, 3)
    assert m.frame_rate == 50.0
    np.testing.assert_allclose(m.positions, pos * factor, rtol=1e-6)  # C3D stores float32
    np.testing.assert_allclose(m.marker("B")[2], np.array([402.0, 504.0, 606.0]) * factor, rtol=1e-6)
    np.testing.assert_allclose(m.timestamps, np.arange(6) / 50.0)


def test_negative_residual_and_zero_points_become_nan(tmp_path):
    pos = _ramp()
    pos[4, 2] = 0.0  # stored as (0, 0, 0): missing
    res = np.zeros((3, 6))
    res[1, 2] = -1.0  # marker B invalid at frame 2
    p = write_c3d(tmp_path / "occluded.c3d", ["A", "B", "C"], pos, residuals=res)
    m = load_c3d_markers(p)
    assert np.isnan(m.marker("B")[2]).all()
    assert np.isnan(m.marker("C")[4]).all()
    assert np.isfinite(m.marker("A")).all()
    assert np.isnan(m.positions).any(axis=2).sum() == 2
    assert m.valid_fraction("B") == pytest.approx(5 / 6)


def test_unknown_unit_is_an_error_and_can_be_overridden(tmp_path):
    p = write_c3d(tmp_path / "furlong.c3d", ["A", "B", "C"], _ramp(), units="furlong")
    with pytest.raises(MotionError) as err:
        load_c3d_markers(p)
    msg = str(err.value)
    assert "unknown marker unit 'furlong'" in msg and "'mm'" in msg and "units=" in msg
    m = load_c3d_markers(p, units="mm")
    assert m.marker("A")[0, 2] == pytest.approx(0.3)


def test_marker_lookup_errors_and_subject_prefix(tmp_path):
    p = write_c3d(tmp_path / "pref.c3d", ["Subj:RHTS", "Subj:RWTS", "LHTS"], _ramp())
    m = load_c3d_markers(p)
    np.testing.assert_array_equal(m.marker("RHTS"), m.marker("Subj:RHTS"))
    assert m.select(["LHTS", "RWTS"]).shape == (6, 2, 3)
    with pytest.raises(MotionError) as err:
        m.marker("XYZ")
    msg = str(err.value)
    assert "no marker named 'XYZ'" in msg and "Subj:RHTS Subj:RWTS LHTS" in msg


def test_not_a_c3d_file(tmp_path):
    p = tmp_path / "fake.c3d"
    p.write_bytes(b"this is not a c3d file at all" * 20)
    with pytest.raises(MotionError, match=r"not a readable C3D file"):
        load_c3d_markers(p)
    with pytest.raises(MotionError, match=r"no such C3D file"):
        load_c3d_markers(tmp_path / "absent.c3d")


# ------------------------------------------------------------------------------ real data

REAL_C3D = {
    "take_book_from_shelf_right_arm_01": 424,
    "hand_to_mouth_right_arm_01": 380,
}
HAND_MARKERS = ("RHTS", "RHPS", "RWTS", "RWPS", "RFRA", "LHTS", "LWTS", "LWPS")
PELVIS = ("RASI", "LASI", "RPSI", "LPSI")


@pytest.mark.realdata
@pytest.mark.parametrize("stem", sorted(REAL_C3D))
def test_real_c3d_loads_in_metres(shared_data, stem):
    m = load_c3d_markers(shared_data / "kit" / f"{stem}.c3d")
    motion = load_motion(shared_data / "kit" / f"{stem}.xml")
    assert m.num_frames == REAL_C3D[stem] == motion.num_frames
    assert m.num_markers == 53
    assert m.frame_rate == pytest.approx(100.0)
    for name in HAND_MARKERS:
        assert name in m.names
    assert np.isfinite(m.positions).all()  # these two recordings have no gaps
    # metres: heel markers on the floor, front-head marker near the 1.83 m subject height
    heel = m.marker("RHEE")[:, 2]
    assert 0.02 < heel.min() and heel.max() < 0.08
    head = m.marker("RFHD")[:, 2]
    assert 1.65 < head.min() and head.max() < 1.85
    assert np.nanmax(np.abs(m.positions)) < 3.0
    # frames line up with the MMM motion: the pelvis markers surround the MMM root, 9 cm above it
    centre = m.select(list(PELVIS)).mean(axis=1)
    dist = np.linalg.norm(centre - motion.root_position, axis=1)
    assert dist.max() < 0.12 and dist.min() > 0.06


@pytest.mark.realdata
def test_real_reach_raises_the_right_hand_to_the_shelf(shared_data):
    m = load_c3d_markers(shared_data / "kit" / "take_book_from_shelf_right_arm_01.c3d")
    z = m.marker("RHTS")[:, 2]
    assert z[0] < 0.9 and z.max() > 1.7  # hand from hip height (0.81 m) up to 1.76 m
    assert m.marker("LHTS")[:, 2].max() < 1.0  # the left hand stays down
