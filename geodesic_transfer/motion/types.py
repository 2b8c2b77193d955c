"""The typed human motion value: :class:`Motion`.

Units and conventions (all arrays are float64 and read-only):

* ``timestamps``      ``(T,)``      seconds, strictly increasing (not re-zeroed by slicing).
* ``root_position``   ``(T, 3)``    metres, world frame (the MMM files store millimetres).
* ``root_rotation``   ``(T, 3, 3)`` rotation matrices (root/pelvis frame -> world) built from
  the three ``RootRotation`` angles ``(a, b, c)`` in file order as
  ``R = Rz(c) @ Ry(b) @ Rx(a)`` (roll-pitch-yaw about the fixed world axes x, y, z), see
  :func:`root_angles_to_matrix` / :func:`matrix_to_root_angles`.
* ``joint_positions`` ``(T, J)``    radians, columns in the order of ``joint_names``.
* ``joint_names``     names exactly as in the file (e.g. ``'RSx_joint'``); every lookup accepts the
  name with or without the ``_joint`` suffix.
* ``subject_height``  metres, ``subject_mass`` kilograms (the KIT database stores the placeholder
  100 kg, so masses are known up to scale only).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from geodesic_transfer.errors import MotionError
from geodesic_transfer.rotations import rpy_matrices

__all__ = ["Motion", "root_angles_to_matrix", "matrix_to_root_angles", "JOINT_SUFFIX"]

JOINT_SUFFIX = "_joint"


def root_angles_to_matrix(angles: np.ndarray) -> np.ndarray:
    """Rotation matrices ``R = Rz(c) Ry(b) Rx(a)`` from ``(..., 3)`` angles ``(a, b, c)`` in rad.

    This is the convention of the MMM ``RootRotation`` element (three angles in file order).
    Returns an array of shape ``(..., 3, 3)``.
    """
    ang = np.asarray(angles, dtype=np.float64)
    if ang.shape[-1:] != (3,):
        raise MotionError(
            f"root rotation angles must have a last axis of length 3 (a, b, c), got shape "
            f"{ang.shape}; pass an array of shape (..., 3)."
        )
    return rpy_matrices(ang)


def matrix_to_root_angles(rotation: np.ndarray) -> np.ndarray:
    """Inverse of :func:`root_angles_to_matrix`: ``(..., 3, 3)`` -> ``(..., 3)`` angles (a, b, c).

    ``b`` lies in ``[-pi/2, pi/2]``, ``a`` and ``c`` in ``(-pi, pi]``. At gimbal lock
    (``|cos b| ~ 0``) ``a`` is set to 0 and ``c`` carries the whole rotation about z.
    """
    R = np.asarray(rotation, dtype=np.float64)
    if R.shape[-2:] != (3, 3):
        raise MotionError(
            f"rotation matrices must have trailing shape (3, 3), got {R.shape}; pass an array of shape (..., 3, 3)."
        )
    cb = np.hypot(R[..., 0, 0], R[..., 1, 0])
    b = np.arctan2(-R[..., 2, 0], cb)
    a = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    c = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    lock = cb < 1e-9
    if np.any(lock):
        a = np.where(lock, 0.0, a)
        c = np.where(lock, np.arctan2(-R[..., 0, 1], R[..., 1, 1]), c)
    return np.stack([a, b, c], axis=-1)


def _readonly(x: Any, shape_msg: str, ndim: int) -> np.ndarray:
    try:
        arr = np.array(x, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise MotionError(
            f"{shape_msg} must be a numeric array, got {type(x).__name__} ({exc}); pass a numpy array of floats."
        ) from exc
    if arr.ndim != ndim:
        raise MotionError(
            f"{shape_msg} must have {ndim} dimension(s), got shape {arr.shape}; reshape it to the documented shape."
        )
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False, repr=False)
class Motion:
    """One human motion: root pose and joint angles over time (see the module docstring)."""

    source: str
    timestamps: np.ndarray
    root_position: np.ndarray
    root_rotation: np.ndarray
    joint_names: tuple[str, ...]
    joint_positions: np.ndarray
    subject_height: float
    subject_mass: float
    #: ``name`` attribute of the ``<Motion>`` element (e.g. ``'subject_id_1229'``), may be empty.
    name: str = ""
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        ts = _readonly(self.timestamps, "timestamps", 1)
        T = ts.shape[0]
        if T < 1:
            raise MotionError(
                "a Motion needs at least one frame, got 0 timestamps; load or slice a non-empty range of frames."
            )
        rp = _readonly(self.root_position, "root_position", 2)
        rr = _readonly(self.root_rotation, "root_rotation", 3)
        jp = _readonly(self.joint_positions, "joint_positions", 2)
        names = tuple(str(n) for n in self.joint_names)
        if rp.shape != (T, 3):
            raise MotionError(
                f"root_position must have shape (T, 3) = ({T}, 3), got {rp.shape}; give one "
                "x, y, z position in metres per timestamp."
            )
        if rr.shape != (T, 3, 3):
            raise MotionError(
                f"root_rotation must have shape (T, 3, 3) = ({T}, 3, 3), got {rr.shape}; give "
                "one rotation matrix per timestamp (use root_angles_to_matrix for angles)."
            )
        if jp.shape != (T, len(names)):
            raise MotionError(
                f"joint_positions must have shape (T, J) = ({T}, {len(names)}) for "
                f"{len(names)} joint names, got {jp.shape}; give one column per joint name."
            )
        index: dict[str, int] = {}
        for i, n in enumerate(names):
            if n in index:
                raise MotionError(
                    f"joint name {n!r} appears twice (columns {index[n]} and {i}); joint names "
                    "must be unique: remove or rename the duplicate."
                )
            index[n] = i
        for label, arr in (("timestamps", ts), ("root_position", rp), ("root_rotation", rr), ("joint_positions", jp)):
            if not np.all(np.isfinite(arr)):
                bad = np.unique(np.nonzero(~np.isfinite(arr.reshape(T, -1)))[0])
                raise MotionError(
                    f"{label} has NaN/inf values at frame(s) {bad[:10].tolist()}; a Motion must "
                    "be finite: repair or drop those frames (load_motion(..., repair_nan=True) "
                    "interpolates a few NaN frames)."
                )
        if T > 1:
            d = np.diff(ts)
            if np.any(d <= 0):
                i = int(np.argmax(d <= 0))
                raise MotionError(
                    f"timestamps must strictly increase, but frame {i + 1} "
                    f"(t={float(ts[i + 1])!r} s) does not come after frame {i} "
                    f"(t={float(ts[i])!r} s); sort the frames and drop duplicates."
                )
        height = float(self.subject_height)
        mass = float(self.subject_mass)
        if not (np.isfinite(height) and height > 0):
            raise MotionError(
                f"subject_height must be a positive number of metres, got {self.subject_height!r};"
                " give the subject's height in metres (e.g. 1.83)."
            )
        if not (np.isfinite(mass) and mass > 0):
            raise MotionError(
                f"subject_mass must be a positive number of kilograms, got {self.subject_mass!r};"
                " give a mass in kg (the KIT database uses the placeholder 100)."
            )
        set_(self, "timestamps", ts)
        set_(self, "root_position", rp)
        set_(self, "root_rotation", rr)
        set_(self, "joint_positions", jp)
        set_(self, "joint_names", names)
        set_(self, "subject_height", height)
        set_(self, "subject_mass", mass)
        set_(self, "source", str(self.source))
        set_(self, "name", str(self.name))
        set_(self, "_index", index)

    # ------------------------------------------------------------------ basic properties
    @property
    def num_frames(self) -> int:
        """Number of frames ``T``."""
        return int(self.timestamps.shape[0])

    @property
    def num_joints(self) -> int:
        """Number of joints ``J``."""
        return len(self.joint_names)

    @property
    def duration(self) -> float:
        """``timestamps[-1] - timestamps[0]`` in seconds."""
        return float(self.timestamps[-1] - self.timestamps[0])

    @property
    def frame_rate(self) -> float:
        """Frames per second, ``1 / median(diff(timestamps))`` (100.0 for the KIT files)."""
        if self.num_frames < 2:
            raise MotionError(
                f"{self.source}: the frame rate needs at least 2 frames, this motion has "
                f"{self.num_frames}; use a motion (or slice) with two or more frames."
            )
        return float(1.0 / np.median(np.diff(self.timestamps)))

    def __repr__(self) -> str:
        rate = f"{self.frame_rate:.6g} Hz" if self.num_frames > 1 else "n/a"
        return (
            f"Motion(source={self.source!r}, name={self.name!r}, frames={self.num_frames}, "
            f"rate={rate}, joints={self.num_joints}, height={self.subject_height} m, "
            f"mass={self.subject_mass} kg)"
        )

    # ------------------------------------------------------------------ joint lookup
    def resolve_joint_name(self, name: str) -> str | None:
        """The file's spelling of ``name`` (accepts it with or without ``_joint``), or None."""
        if name in self._index:
            return name
        if not name.endswith(JOINT_SUFFIX) and name + JOINT_SUFFIX in self._index:
            return name + JOINT_SUFFIX
        if name.endswith(JOINT_SUFFIX) and name[: -len(JOINT_SUFFIX)] in self._index:
            return name[: -len(JOINT_SUFFIX)]
        return None

    def has_joint(self, name: str) -> bool:
        """Whether the motion has ``name`` (with or without the ``_joint`` suffix)."""
        return self.resolve_joint_name(name) is not None

    def joint_index(self, name: str) -> int:
        """Column of ``name`` in ``joint_positions`` (with or without the ``_joint`` suffix)."""
        resolved = self.resolve_joint_name(name)
        if resolved is None:
            raise MotionError(self._missing_message([name]))
        return self._index[resolved]

    def joint(self, name: str) -> np.ndarray:
        """Angle of one joint over time, ``(T,)`` rad (read-only view)."""
        return self.joint_positions[:, self.joint_index(name)]

    def select_joints(self, names: Iterable[str]) -> np.ndarray:
        """Angles of ``names`` over time, ``(T, len(names))`` rad, columns in the given order."""
        if isinstance(names, str):
            names = [names]
        names = list(names)
        resolved = [self.resolve_joint_name(n) for n in names]
        missing = [n for n, r in zip(names, resolved, strict=True) if r is None]
        if missing:
            raise MotionError(self._missing_message(missing))
        cols = [self._index[r] for r in resolved]  # type: ignore[index]
        return self.joint_positions[:, cols]

    def _missing_message(self, missing: list[str]) -> str:
        available = " ".join(self.joint_names) if self.joint_names else "(no joints)"
        return (
            f"{self.source}: joint(s) {', '.join(repr(m) for m in missing)} not in this motion; "
            f"it has {self.num_joints} joints: {available}. Names are matched with or without the "
            f"'{JOINT_SUFFIX}' suffix; use one of those names or a motion recorded with those "
            "joints."
        )

    # ------------------------------------------------------------------ frames
    def slice_frames(self, start: int | None = None, stop: int | None = None) -> Motion:
        """Frames ``start:stop`` (Python slice semantics, negative indices allowed).

        Timestamps keep their values (they are not shifted to start at 0).
        """
        sl = slice(start, stop)
        idx = range(self.num_frames)[sl]
        if len(idx) == 0:
            raise MotionError(
                f"{self.source}: slice_frames({start}, {stop}) selects no frames of a motion with "
                f"{self.num_frames} frames; choose 0 <= start < stop <= {self.num_frames}."
            )
        return Motion(
            source=self.source,
            timestamps=self.timestamps[sl],
            root_position=self.root_position[sl],
            root_rotation=self.root_rotation[sl],
            joint_names=self.joint_names,
            joint_positions=self.joint_positions[sl],
            subject_height=self.subject_height,
            subject_mass=self.subject_mass,
            name=self.name,
        )

    def root_angles(self) -> np.ndarray:
        """The root rotation as ``(T, 3)`` angles ``(a, b, c)`` with ``R = Rz(c) Ry(b) Rx(a)``."""
        return matrix_to_root_angles(self.root_rotation)
