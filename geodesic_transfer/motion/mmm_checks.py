"""Checks of what an MMM reader returned (timestamps increasing and finite, values finite)
and the repair of short NaN runs by linear interpolation in time (``repair_nan``)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from geodesic_transfer.errors import MotionError
from geodesic_transfer.motion.mmm_parse import (
    MotionWarning,
    RawMotion,
)

#: ``repair_nan=True`` interpolates at most this fraction of all frames ...
MAX_REPAIR_FRACTION = 0.05
#: ... in runs of at most this many consecutive frames.
MAX_REPAIR_RUN = 10


def check_timestamps(ts: np.ndarray, lines: np.ndarray, src: Path, where: str, label: str) -> None:
    bad = np.flatnonzero(~np.isfinite(ts))
    if bad.size:
        i = int(bad[0])
        raise MotionError(
            f"{src}: {where}: {label} {i} (line {lines[i]}) has timestep {float(ts[i])!r}; "
            "timesteps must be finite numbers of seconds (they cannot be repaired): fix or drop "
            f"that {label}."
        )
    d = np.diff(ts)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        problems = []
        for i in bad[:5]:
            i = int(i)
            kind = "duplicates" if d[i] == 0 else "goes back from"
            problems.append(
                f"{label} {i + 1} (t={float(ts[i + 1])!r} s, line {lines[i + 1]}) {kind} "
                f"{label} {i} (t={float(ts[i])!r} s, line {lines[i]})"
            )
        more = f" and {bad.size - 5} more" if bad.size > 5 else ""
        dup = bool(np.any(d[bad] == 0))
        back = bool(np.any(d[bad] < 0))
        what = " and ".join(x for x, on in (("duplicated", dup), ("non-increasing", back)) if on)
        raise MotionError(
            f"{src}: {where} has {what} timestamps: {'; '.join(problems)}{more}. Timestamps must "
            "strictly increase; drop the duplicated frames or sort the frames by time."
        )


def _runs(rows: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs ``(first, last)`` of consecutive indices in sorted ``rows``."""
    if rows.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(rows) > 1)
    starts = np.concatenate([[rows[0]], rows[breaks + 1]])
    ends = np.concatenate([rows[breaks], [rows[-1]]])
    return [(int(a), int(b)) for a, b in zip(starts, ends, strict=True)]


def check_values(raw: RawMotion, src: Path, repair_nan: bool) -> None:
    """Reject inf; reject NaN or (``repair_nan``) interpolate a few NaN frames in place."""
    channels = [
        "RootPosition x",
        "RootPosition y",
        "RootPosition z",
        "RootRotation a",
        "RootRotation b",
        "RootRotation c",
    ] + [f"joint {n!r}" for n in raw.joint_names]
    data = np.hstack([raw.root_position_mm, raw.root_angles, raw.joint_positions])
    lines = np.hstack(
        [
            np.repeat(raw.position_lines[:, None], 3, 1),
            np.repeat(raw.rotation_lines[:, None], 3, 1),
            raw.joint_lines,
        ]
    )
    T = data.shape[0]
    label = raw.row_label

    def describe(mask: np.ndarray, limit: int = 10) -> str:
        fr, ch = np.nonzero(mask)
        items = [
            f"{label} {f} (t={raw.timestamps[f]:.6g} s, line {lines[f, c]}) {channels[c]}"
            for f, c in zip(fr[:limit], ch[:limit], strict=True)
        ]
        more = f" and {fr.size - limit} more" if fr.size > limit else ""
        return "; ".join(items) + more

    inf = np.isinf(data)
    if inf.any():
        raise MotionError(
            f"{src}: infinite values at {describe(inf)}. Values must be finite (inf is a corrupt "
            "value, not a missing one, so repair_nan does not apply): fix those values in the file."
        )
    nan = np.isnan(data)
    if not nan.any():
        return
    rows = np.flatnonzero(nan.any(axis=1))
    runs = _runs(rows)
    longest = max(b - a + 1 for a, b in runs)
    limit_frames = int(np.floor(MAX_REPAIR_FRACTION * T))
    repairable = rows.size <= limit_frames and longest <= MAX_REPAIR_RUN
    rule = (
        f"repair_nan=True interpolates at most {MAX_REPAIR_FRACTION:.0%} of the frames "
        f"({limit_frames} of {T} here) in runs of at most {MAX_REPAIR_RUN} consecutive frames"
    )
    if not repair_nan or not repairable:
        found = f"{src}: NaN values in {rows.size} {label}(s) (longest run {longest}): {describe(nan)}."
        if repair_nan:
            raise MotionError(
                f"{found} Too many to repair: {rule}. Re-export the motion or cut the damaged part out of the file."
            )
        hint = (
            "to interpolate them linearly per channel, pass load_motion(..., repair_nan=True) "
            "(in an experiment or transfer config: scene.motion.repair_nan: true)"
            if repairable
            else f"they are too many to repair ({rule}): re-export the motion or cut the damaged part out of the file"
        )
        raise MotionError(f"{found} Motion values must be finite; {hint}.")
    t = raw.timestamps
    for c in np.flatnonzero(nan.any(axis=0)):
        col = data[:, c]
        good = ~nan[:, c]
        values = col[good]
        if 3 <= c < 6:  # rotation angles: interpolate across +-pi wrap-arounds
            values = np.unwrap(values)
        col[~good] = np.interp(t[~good], t[good], values)
    raw.root_position_mm = data[:, 0:3]
    raw.root_angles = data[:, 3:6]
    raw.joint_positions = data[:, 6:]
    spans = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs)
    warnings.warn(
        f"{src}: repaired NaN values in {rows.size} {label}(s) [{spans}] of {T} by linear "
        f"interpolation in time per channel (edge frames take the nearest valid value): "
        f"{describe(nan)}.",
        MotionWarning,
        stacklevel=3,
    )
