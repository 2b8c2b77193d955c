"""Check the MMM arm against the motion-capture markers of the same recording.

The KIT database motions were fitted to Vicon markers (KIT marker set) by the MMM converter.
Placing the scaled MMM model with the recorded root pose and joint angles and reading its
virtual markers (offsets of ``mmm.xml``, encoded in :data:`.mmm_tables.MARKERS` and scaled by the
subject's height, as the Winter model processor does) must reproduce the C3D markers to within
the converter's own fitting error (its logs report ~30 mm average over all markers).

Markers compared (right side shown; the left uses the 'L' names):

* hand: ``RHTS`` (the primary hand marker, on the back of the hand), ``RHPS``, ``RIFD``
  (index finger: the model keeps the fingers straight, so it follows finger flexion poorly);
* wrist: ``RWTS``, ``RWPS`` and their midpoint ``RWRIST_MID`` (close to the wrist joint centre),
  ``RFRA`` (forearm);
* elbow / upper arm / shoulder: ``RAEL``, ``RAOL``, ``RUPA``, ``RSHO``;
* torso: ``RBAK``, ``STRN``, ``T10``, ``C7``, ``CLAV``, ``L3`` (they test the torso chain).

Errors are Euclidean distances in metres per frame; frames where the C3D marker is missing (NaN)
are left out of the statistics.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from geodesic_transfer.errors import MotionError
from geodesic_transfer.human.mmm_arm import HumanArm, mmm_arm
from geodesic_transfer.human.mmm_tables import side_prefix
from geodesic_transfer.motion.c3d_markers import MarkerTrajectories
from geodesic_transfer.motion.types import Motion

__all__ = ["model_marker_positions", "validate_against_markers", "hand_marker_name"]


def hand_marker_name(side: str) -> str:
    """The primary hand marker: 'RHTS' (right) or 'LHTS' (left)."""
    return side_prefix(side) + "HTS"


def model_marker_positions(motion: Motion, arm: HumanArm, names: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """World positions (T, 3) m of the model's virtual markers for every frame of ``motion``."""
    table = arm.marker_points(names)
    links = [link for link, _ in table.values()]
    points = np.stack([offset for _, offset in table.values()])
    x = arm.world_points(motion, links, points).numpy()
    return {n: x[:, i] for i, n in enumerate(table)}


def _stats(err: np.ndarray) -> dict[str, float]:
    ok = err[np.isfinite(err)]
    if ok.size == 0:
        return {
            "median_m": float("nan"),
            "p90_m": float("nan"),
            "mean_m": float("nan"),
            "max_m": float("nan"),
            "valid_frames": 0,
        }
    return {
        "median_m": float(np.median(ok)),
        "p90_m": float(np.percentile(ok, 90)),
        "mean_m": float(np.mean(ok)),
        "max_m": float(np.max(ok)),
        "valid_frames": int(ok.size),
    }


def validate_against_markers(
    motion: Motion,
    markers: MarkerTrajectories,
    side: str = "right",
    *,
    arm: HumanArm | None = None,
    names: Sequence[str] | None = None,
) -> dict:
    """Compare model markers with the C3D markers of the same recording.

    ``arm`` defaults to ``mmm_arm(side, motion.subject_height, motion.subject_mass)``; ``names``
    defaults to every model marker that the C3D file has. Returns a dict:

    * ``'markers'``: name -> {'median_m', 'p90_m', 'mean_m', 'max_m', 'valid_frames'},
      including the derived ``'<S>WRIST_MID'`` (midpoint of WTS/WPS);
    * ``'hand_marker'`` (e.g. 'RHTS'), ``'hand_median_m'``, ``'hand_p90_m'``;
    * ``'all_median_m'``, ``'all_p90_m'``: over all compared markers and frames (derived
      midpoint excluded);
    * ``'errors'``: name -> (T,) error per frame (m, NaN where the marker is missing);
    * ``'model'``, ``'measured'``: name -> (T, 3) world positions (m);
    * ``'side'``, ``'frames'``, ``'timestamps'`` ((T,) s), ``'motion'``, ``'c3d'`` (sources).
    """
    if motion.num_frames != markers.num_frames:
        raise MotionError(
            f"{motion.source} has {motion.num_frames} frames but {markers.source} has "
            f"{markers.num_frames}; pass the C3D file of the same recording (the KIT database "
            "stores them one to one)."
        )
    arm = arm or mmm_arm(side, motion.subject_height, motion.subject_mass)
    if arm.side != side:
        raise MotionError(f"arm is the {arm.side} arm but side={side!r} was asked for.")
    if names is None:
        names = [n for n in arm.marker_points() if markers.has_marker(n)]
    measured = {n: markers.marker(n) for n in names}  # refuses missing and ambiguous names
    model = model_marker_positions(motion, arm, names)
    p = arm.prefix
    wts, wps = f"{p}WTS", f"{p}WPS"
    if wts in model and wps in model:
        mid = f"{p}WRIST_MID"
        model[mid] = 0.5 * (model[wts] + model[wps])
        measured[mid] = 0.5 * (measured[wts] + measured[wps])
    errors = {n: np.linalg.norm(model[n] - measured[n], axis=-1) for n in model}
    stats = {n: _stats(e) for n, e in errors.items()}
    all_err = np.concatenate([errors[n] for n in names])
    overall = _stats(all_err)
    hand = hand_marker_name(side)
    return {
        "motion": motion.source,
        "c3d": markers.source,
        "side": side,
        "frames": motion.num_frames,
        "timestamps": np.asarray(motion.timestamps),
        "markers": stats,
        "hand_marker": hand if hand in stats else None,
        "hand_median_m": stats[hand]["median_m"] if hand in stats else float("nan"),
        "hand_p90_m": stats[hand]["p90_m"] if hand in stats else float("nan"),
        "all_median_m": overall["median_m"],
        "all_p90_m": overall["p90_m"],
        "errors": errors,
        "model": model,
        "measured": measured,
    }
