"""The scaled MMM arm, placed by the recorded motion, reproduces the recording's C3D markers."""

from __future__ import annotations

import numpy as np
import pytest

from geodesic_transfer.errors import MotionError
from geodesic_transfer.human import mmm_arm, model_marker_positions, validate_against_markers
from geodesic_transfer.motion import load_c3d_markers, load_motion

RECORDINGS = ("take_book_from_shelf_right_arm_01", "hand_to_mouth_right_arm_01")

pytestmark = pytest.mark.realdata


@pytest.fixture(scope="module")
def recordings(shared_data):
    kit = shared_data / "kit"
    return {s: (load_motion(kit / f"{s}.xml"), load_c3d_markers(kit / f"{s}.c3d")) for s in RECORDINGS}


def _print(stem, report):
    print(
        f"\n{stem} ({report['side']}): hand {report['hand_marker']} median "
        f"{report['hand_median_m'] * 1e3:.1f} mm, p90 {report['hand_p90_m'] * 1e3:.1f} mm; "
        f"all markers median {report['all_median_m'] * 1e3:.1f} mm"
    )
    for name, s in report["markers"].items():
        print(f"  {name:11s} median {s['median_m'] * 1e3:6.1f} mm  p90 {s['p90_m'] * 1e3:6.1f} mm")


@pytest.mark.parametrize("stem", RECORDINGS)
def test_right_arm_reproduces_the_markers(recordings, stem):
    motion, markers = recordings[stem]
    report = validate_against_markers(motion, markers, "right")
    _print(stem, report)
    s = report["markers"]
    assert report["hand_marker"] == "RHTS"
    assert report["frames"] == motion.num_frames
    # issue target: hand marker median under 40 mm (found: 23.7 and 30.7 mm)
    assert report["hand_median_m"] < 0.040
    assert report["hand_p90_m"] < 0.045
    for name in ("RWTS", "RWPS", "RWRIST_MID", "RHPS", "RIFD"):
        assert s[name]["median_m"] < 0.035, name
    # all compared markers (arm + torso): about 31-32 mm, like the converter's ~30 mm average
    assert report["all_median_m"] < 0.035
    assert max(v["median_m"] for v in s.values()) < 0.080  # worst: RUPA, a placement offset
    for name, err in report["errors"].items():
        assert err.shape == (motion.num_frames,), name
        assert np.isfinite(err).all(), name
    assert all(v["valid_frames"] == motion.num_frames for v in s.values())


@pytest.mark.parametrize("stem", RECORDINGS)
def test_left_arm_reproduces_the_markers(recordings, stem):
    motion, markers = recordings[stem]
    report = validate_against_markers(motion, markers, "left")
    _print(stem, report)
    assert report["hand_marker"] == "LHTS"
    assert report["hand_median_m"] < 0.020  # the resting left hand: 11-13 mm
    assert report["markers"]["LWRIST_MID"]["median_m"] < 0.030
    assert report["all_median_m"] < 0.035


def test_wrong_height_is_worse(recordings):
    motion, markers = recordings["take_book_from_shelf_right_arm_01"]
    good = validate_against_markers(motion, markers, "right")
    small = validate_against_markers(motion, markers, "right", arm=mmm_arm("right", 1.60, motion.subject_mass))
    assert small["hand_median_m"] > good["hand_median_m"] + 0.02
    assert small["all_median_m"] > good["all_median_m"] + 0.01


def test_model_positions_and_errors(recordings):
    motion, markers = recordings["hand_to_mouth_right_arm_01"]
    arm = mmm_arm("right", motion.subject_height, motion.subject_mass)
    pos = model_marker_positions(motion, arm, ["RHTS", "STRN"])
    assert set(pos) == {"RHTS", "STRN"}
    assert pos["RHTS"].shape == (motion.num_frames, 3)
    # the hand rises to the mouth: its highest point is near the sternum marker's height + 0.2 m
    assert pos["RHTS"][:, 2].max() > pos["STRN"][:, 2].max() + 0.1
    with pytest.raises(MotionError, match="frames"):
        validate_against_markers(motion.slice_frames(0, 10), markers, "right")
    with pytest.raises(MotionError, match="no marker"):
        validate_against_markers(motion, markers, "right", names=["RHTS", "NOPE"])


def test_subject_prefixed_labels_give_the_same_report(recordings):
    """C3D labels may carry a "Subject:" prefix; the report resolves them like plain names."""
    from dataclasses import replace

    motion, markers = recordings["take_book_from_shelf_right_arm_01"]
    prefixed = replace(markers, names=tuple(f"Subject:{n}" for n in markers.names))
    plain, with_prefix = (validate_against_markers(motion, m, "right") for m in (markers, prefixed))
    assert with_prefix["markers"].keys() == plain["markers"].keys()
    assert with_prefix["hand_median_m"] == plain["hand_median_m"]


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _degrees(a, b):
    return np.degrees(np.arccos(np.clip((a * b).sum(-1), -1.0, 1.0)))


@pytest.mark.parametrize("stem", RECORDINGS)
def test_palm_correspondence_agrees_with_the_hand_markers(recordings, stem):
    """The robot palm normal, mapped into the human's world frame through the palm
    correspondence (R_robot = R_base_mmm R_shoulder_tcp C), agrees with the palm plane of the
    C3D wrist and hand markers: within 35 deg on every frame, 25 deg in the median (measured:
    max 30 / 32, median 22 / 23 deg; the markers' plane is tilted about TCP y, the hand being
    thicker at the wrist), where a palm turned by 90 deg about the hand's long axis would be 85
    deg or more off in the median."""
    import torch

    from geodesic_transfer.retarget.keyposes import HUMAN_PALM_AXIS, ROBOT_PALM_AXIS, hand_alignment
    from geodesic_transfer.robot.registry import load_robot

    motion, markers = recordings[stem]
    arm = mmm_arm("right", motion.subject_height, motion.subject_mass)
    C = hand_alignment("right", load_robot("armar6", "right"))
    robot_palm = C @ torch.tensor(ROBOT_PALM_AXIS, dtype=torch.float64)
    assert torch.allclose(robot_palm, torch.tensor(HUMAN_PALM_AXIS["right"], dtype=torch.float64))
    R_world_tcp = arm.world_link_poses(motion)[:, :3, :3].numpy()
    mapped = R_world_tcp @ robot_palm.numpy()  # R_base_mmm cancels: back in the human's world frame
    m = {n: markers.marker(n) for n in ("RHTS", "RHPS", "RWTS", "RWPS")}
    distal = 0.5 * (m["RHTS"] + m["RHPS"]) - 0.5 * (m["RWTS"] + m["RWPS"])
    thumbward = 0.5 * (m["RHTS"] + m["RWTS"]) - 0.5 * (m["RHPS"] + m["RWPS"])
    palm = _unit(np.cross(thumbward, distal))  # right hand: towards the palm
    angle = _degrees(mapped, palm)
    valid = ~np.isnan(angle)
    assert valid.sum() > 0.9 * len(angle)
    assert float(np.median(angle[valid])) < 25.0 and float(angle[valid].max()) < 35.0
    turned = _degrees(R_world_tcp @ np.array([0.0, 1.0, 0.0]), palm)
    assert float(np.nanmedian(turned)) > 85.0
    along = _degrees(R_world_tcp @ np.array([0.0, 0.0, 1.0]), _unit(distal))
    assert float(np.nanmedian(along)) < 25.0  # TCP z: the hand's distal direction
