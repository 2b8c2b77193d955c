"""Marker trajectories from C3D files (via ``ezc3d``), in metres.

``positions[t, i]`` is marker ``names[i]`` at frame ``t`` as ``(x, y, z)`` in metres in the lab
frame of the recording. Invalid samples are NaN: those with a negative residual (the C3D way of
marking an occluded or unlabelled marker) and those stored as exactly ``(0, 0, 0)`` (what several
capture programs write for a missing marker).

The unit comes from the ``POINT:UNITS`` parameter (``mm``, ``cm``, ``dm`` or ``m``); the KIT
Vicon files store ``mm``. Frame ``0`` is the first frame stored in the file (the C3D header's
``first_frame`` is kept as :attr:`MarkerTrajectories.first_frame`); for the KIT database, the
stored frames correspond one to one to the frames of the converted MMM XML file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geodesic_transfer.errors import MotionError

__all__ = ["MarkerTrajectories", "load_c3d_markers", "UNIT_TO_METRES"]

#: Accepted ``POINT:UNITS`` values and their factor to metres.
UNIT_TO_METRES = {
    "mm": 1e-3,
    "millimeter": 1e-3,
    "millimetre": 1e-3,
    "cm": 1e-2,
    "dm": 1e-1,
    "m": 1.0,
    "meter": 1.0,
    "metre": 1.0,
}


@dataclass(frozen=True, eq=False, repr=False)
class MarkerTrajectories:
    """Marker positions of one C3D recording: ``positions`` ``(T, N, 3)`` metres, NaN = missing."""

    names: tuple[str, ...]
    positions: np.ndarray
    frame_rate: float
    source: str = ""
    #: the C3D header's first frame number (frame 0 of ``positions`` is this frame of the capture)
    first_frame: int = 0

    def __post_init__(self) -> None:
        pos = np.array(self.positions, dtype=np.float64, copy=True)
        names = tuple(str(n) for n in self.names)
        if pos.ndim != 3 or pos.shape[1:] != (len(names), 3):
            raise MotionError(
                f"marker positions must have shape (T, N, 3) with N = {len(names)} names, got "
                f"{pos.shape}; give one (x, y, z) per marker name and frame."
            )
        rate = float(self.frame_rate)
        if not (np.isfinite(rate) and rate > 0):
            raise MotionError(
                f"marker frame_rate must be a positive number of Hz, got {self.frame_rate!r}; "
                "give the capture rate, e.g. 100."
            )
        pos.flags.writeable = False
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "frame_rate", rate)
        object.__setattr__(self, "source", str(self.source))
        object.__setattr__(self, "first_frame", int(self.first_frame))

    @property
    def num_frames(self) -> int:
        return int(self.positions.shape[0])

    @property
    def num_markers(self) -> int:
        return len(self.names)

    @property
    def timestamps(self) -> np.ndarray:
        """``(T,)`` seconds from the first stored frame: ``arange(T) / frame_rate``."""
        return np.arange(self.num_frames) / self.frame_rate

    def __repr__(self) -> str:
        return (
            f"MarkerTrajectories(source={self.source!r}, frames={self.num_frames}, "
            f"markers={self.num_markers}, rate={self.frame_rate:g} Hz)"
        )

    def _matches(self, name: str) -> list[int]:
        hits = [i for i, n in enumerate(self.names) if n == name]
        if not hits:  # labels may carry a subject prefix, "Subject:RHTS"
            hits = [i for i, n in enumerate(self.names) if n.rsplit(":", 1)[-1] == name]
        return hits

    def has_marker(self, name: str) -> bool:
        """Whether a label is ``name`` (or ``Subject:name``)."""
        return bool(self._matches(name))

    def _resolve(self, name: str) -> int:
        hits = self._matches(name)
        if len(hits) == 1:
            return hits[0]
        if not hits:
            raise MotionError(
                f"{self.source}: no marker named {name!r}; the file has {self.num_markers} "
                f"markers: {' '.join(self.names)}. Use one of those names (a 'Subject:' prefix "
                "may be left out)."
            )
        raise MotionError(
            f"{self.source}: marker name {name!r} is ambiguous, it matches columns {hits} "
            f"({', '.join(self.names[i] for i in hits)}); use the full label."
        )

    def marker(self, name: str) -> np.ndarray:
        """Trajectory of one marker, ``(T, 3)`` metres (NaN where missing)."""
        return self.positions[:, self._resolve(name)]

    def select(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        """Trajectories of ``names``, ``(T, len(names), 3)`` metres."""
        return self.positions[:, [self._resolve(n) for n in names]]

    def valid_fraction(self, name: str) -> float:
        """Fraction of frames where marker ``name`` is present (not NaN)."""
        m = self.marker(name)
        return float(np.mean(np.all(np.isfinite(m), axis=1)))


def _param(params: dict, group: str, name: str):
    g = params.get(group)
    if g is None or name not in g:
        return None
    return g[name].get("value")


def load_c3d_markers(path: str | os.PathLike[str], *, units: str | None = None) -> MarkerTrajectories:
    """Read all 3-D point trajectories of a C3D file, converted to metres.

    ``units`` overrides the file's ``POINT:UNITS`` (use only for files that store a wrong unit).
    """
    src = Path(path)
    try:
        import ezc3d
    except ImportError as exc:  # pragma: no cover - ezc3d is a declared dependency
        raise MotionError(
            "reading C3D files needs the ezc3d package, which is not installed; install it with `pip install ezc3d`."
        ) from exc
    if not src.is_file():
        raise MotionError(f"{src}: no such C3D file; give the path of an existing .c3d recording.")
    try:
        c3d = ezc3d.c3d(str(src))
    except Exception as exc:  # ezc3d raises plain RuntimeError/IOError on bad files
        raise MotionError(
            f"{src}: not a readable C3D file ({exc}); give a C3D recording (Vicon/Qualisys "
            "export) or download it again."
        ) from exc
    params = c3d["parameters"]
    labels = list(_param(params, "POINT", "LABELS") or [])
    for extra in ("LABELS2", "LABELS3", "LABELS4"):  # C3D stores > 255 labels in LABELS2...
        labels += list(_param(params, "POINT", extra) or [])
    data = np.asarray(c3d["data"]["points"], dtype=np.float64)  # (4, N, T)
    n = data.shape[1]
    names = [str(s).strip() for s in labels[:n]]
    if len(names) < n:
        names += [f"unlabelled_{i}" for i in range(len(names), n)]

    if units is None:
        unit_value = _param(params, "POINT", "UNITS")
        if not unit_value:
            raise MotionError(
                f"{src}: the C3D file has no POINT:UNITS parameter, so the length unit of the "
                f"markers is unknown; allowed units are {sorted(UNIT_TO_METRES)}: pass "
                "load_c3d_markers(..., units='mm') if you know it."
            )
        units = str(unit_value[0])
    key = units.strip().lower()
    if key not in UNIT_TO_METRES:
        raise MotionError(
            f"{src}: unknown marker unit {units!r} (POINT:UNITS); allowed units are "
            f"{sorted(UNIT_TO_METRES)}: pass load_c3d_markers(..., units=...) with the right one."
        )
    scale = UNIT_TO_METRES[key]

    rate_value = _param(params, "POINT", "RATE")
    rate = (
        float(np.ravel(rate_value)[0])
        if rate_value is not None and len(np.ravel(rate_value))
        else float(c3d["header"]["points"]["frame_rate"])
    )

    pos = data[:3].transpose(2, 1, 0) * scale  # (T, N, 3)
    residuals = c3d["data"].get("meta_points", {}).get("residuals")
    if residuals is not None:
        res = np.asarray(residuals, dtype=np.float64)[0].T  # (T, N)
        pos[res < 0] = np.nan
    pos[np.all(pos == 0.0, axis=2)] = np.nan
    first = int(c3d["header"]["points"].get("first_frame", 0))
    return MarkerTrajectories(names=tuple(names), positions=pos, frame_rate=rate, source=str(src), first_frame=first)
