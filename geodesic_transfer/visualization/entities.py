"""Names and values shared by everything that logs to Rerun: the timelines, the fixed
entity paths, colours, and validation of the arrays handed to the recorder.

Units: metres, seconds, radians; colours RGB(A) as floats in [0, 1] or integers in [0, 255].

Timelines
---------
``motion_time``  duration timeline, seconds from the start of the motion (human and robot
                 trajectories, per-time-step metrics).
``iteration``    sequence timeline, solver iterations (energies, IK residuals).

Entity paths (fixed; ``{variant}`` is e.g. ``baseline``/``ours``, ``{link}`` a URDF link)
--------------------------------------------------------------------------------------------
``/``                                       ViewCoordinates RIGHT_HAND_Z_UP (static)
``human/skeleton``                          LineStrips3D + Points3D per frame (motion_time):
                                            shoulder-elbow-wrist-hand (tcp)
``human/hand_path``                         LineStrips3D, the whole hand path (static)
``human/segments/boundaries``               Points3D, hand at segment boundaries (static)
``human/keyposes``                          Points3D, key poses (static; API only: the
                                            pipeline's key poses are the segment boundaries)
``mapping/keyposes_robot``                  Points3D, key poses in the robot world frame (static)
``mapping/human_hand_path``                 LineStrips3D, the scaled human hand path in the robot
                                            world frame (static)
``mapping/ik/{i}``                          Points3D target+reached, LineStrips3D error (static);
``mapping/ik/{i}/residual``                 Scalars over ``iteration`` (when residuals are given)
``robot/{variant}/links/{link}``            Transform3D per step (motion_time: the human timing;
                                            executable_time: the executable one) + Mesh3D (static,
                                            in the link frame)
``robot/{variant}/links/{link}/capsules``   Capsules3D in the link frame (static)
``robot/{variant}/links/{link}/boxes``      Boxes3D in the link frame (static): the torso,
                                            clavicles, neck and platform bodies
``robot/{variant}/capsules``                Capsules3D in the world frame per step (motion_time)
``robot/{variant}/hand_path``               LineStrips3D, the robot hand path (static)
``world/obstacles/boxes``                   Boxes3D (static)
``world/obstacles/spheres``                 Points3D with radii (static)
``world/obstacles/capsules``                Capsules3D (static)
``metric/{variant}/min_self_distance``      Scalars over motion_time
``metric/{variant}/min_obstacle_distance``  Scalars over motion_time
``metric/{variant}/joint_margin/{joint}``   Scalars over motion_time
``metric/{variant}/barrier/{term}``         Scalars over motion_time
``metric/{variant}/{name}``                 any other per-step scalar
``timing/{variant}/{name}``                 Scalars over executable_time: velocity, acceleration
                                            and torque ratio (max over joints of |x| / limit)
``solver/{variant}/energy``                 Scalars over iteration
``solver/{variant}/{name}``                 any other per-iteration scalar
``scores``                                  TextDocument (markdown table, static)
``run/status``                              TextDocument: "complete" or the error (static)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from geodesic_transfer.errors import RecordingError

APPLICATION_ID = "geodesic-transfer"
RECORDING_FILENAME = "recording.rrd"
MOTION_TIME = "motion_time"
ITERATION = "iteration"
EXECUTABLE_TIME = "executable_time"  # the executable trajectory's own clock (timing/)

ENTITY_PATHS: dict[str, str] = {
    "human_skeleton": "human/skeleton",
    "human_hand_path": "human/hand_path",
    "human_segment_boundaries": "human/segments/boundaries",
    "human_keyposes": "human/keyposes",
    "mapping_keyposes_robot": "mapping/keyposes_robot",
    "mapping_hand_path": "mapping/human_hand_path",
    "mapping_ik": "mapping/ik/{i}",
    "mapping_ik_residual": "mapping/ik/{i}/residual",
    "robot_link": "robot/{variant}/links/{link}",
    "robot_link_capsules": "robot/{variant}/links/{link}/capsules",
    "robot_link_boxes": "robot/{variant}/links/{link}/boxes",
    "robot_capsules": "robot/{variant}/capsules",
    "robot_hand_path": "robot/{variant}/hand_path",
    "obstacle_boxes": "world/obstacles/boxes",
    "obstacle_spheres": "world/obstacles/spheres",
    "obstacle_capsules": "world/obstacles/capsules",
    "min_self_distance": "metric/{variant}/min_self_distance",
    "min_obstacle_distance": "metric/{variant}/min_obstacle_distance",
    "joint_margin": "metric/{variant}/joint_margin/{joint}",
    "barrier": "metric/{variant}/barrier/{term}",
    "metric": "metric/{variant}/{name}",
    "timing": "timing/{variant}/{name}",
    "solver_energy": "solver/{variant}/energy",
    "solver_scalar": "solver/{variant}/{name}",
    "scores": "scores",
    "status": "run/status",
}

# Colours (RGBA uint8) of the human and the obstacles; the variants take the plots' colours
# (evaluation/style.py)
HUMAN_COLOR = (230, 140, 40, 255)
OBSTACLE_COLOR = (200, 60, 60, 110)


def path_part(name: Any) -> str:
    """One entity-path part; characters Rerun treats specially ('/', spaces, ...) are escaped."""
    text = str(name)
    if not text:
        raise RecordingError("an entity-path part (variant, link, joint or term name) is empty.")
    import rerun as rr  # here, so that matplotlib rendering (meshes, render) does not load Rerun

    return rr.escape_entity_path_part(text)


def entity_path(key: str, **fields: Any) -> str:
    """The entity path ``ENTITY_PATHS[key]`` with its ``{fields}`` filled (and escaped)."""
    try:
        template = ENTITY_PATHS[key]
    except KeyError:
        raise RecordingError(f"unknown entity-path key '{key}'; known keys: {', '.join(ENTITY_PATHS)}") from None
    try:
        return template.format(**{k: path_part(v) for k, v in fields.items()})
    except KeyError as error:
        raise RecordingError(f"entity path '{template}' needs the field {error}.") from None


# --------------------------------------------------------------------------- helpers


def as_array(value: Any, name: str, tail: tuple[int, ...], ndim: int | None = None) -> np.ndarray:
    """float64 array whose trailing dims are ``tail`` (``-1`` = any), finite."""
    arr = np.asarray(value, dtype=np.float64)
    if ndim is not None and arr.ndim != ndim:
        raise RecordingError(f"{name} must have {ndim} dimensions (trailing shape {tail}), got shape {arr.shape}.")
    if tail:
        ok = arr.ndim >= len(tail) and all(
            t == -1 or s == t for s, t in zip(arr.shape[arr.ndim - len(tail) :], tail, strict=True)
        )
        if not ok:
            raise RecordingError(f"{name} must have trailing shape {tail}, got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise RecordingError(f"{name} has NaN or infinite values; only finite values can be logged.")
    return arr


def as_times(times: Any, n: int | None = None, name: str = "times") -> np.ndarray:
    t = as_array(times, name, (), ndim=1)
    if n is not None and len(t) != n:
        raise RecordingError(f"{name} has {len(t)} entries but the data has {n} time steps.")
    return t


def as_color(color: Any, default=(200, 200, 200, 255)) -> np.ndarray:
    """RGBA uint8 of one colour (floats in [0, 1] or ints in [0, 255]); ``(N, 3|4)`` per element."""
    if color is None:
        color = default
    c = np.asarray(color)
    if c.shape[-1] not in (3, 4):
        raise RecordingError(f"a colour needs 3 or 4 channels (RGB or RGBA), got shape {c.shape}.")
    if np.issubdtype(c.dtype, np.floating) and c.size and float(np.max(c)) <= 1.0:
        c = np.round(np.clip(c, 0.0, 1.0) * 255.0)
    c = np.clip(c, 0, 255).astype(np.uint8)
    if c.shape[-1] == 3:
        c = np.concatenate([c, np.full(c.shape[:-1] + (1,), 255, np.uint8)], axis=-1)
    return c


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` -> unit quaternions ``(..., 4)`` as x, y, z, w with
    w >= 0 (scipy's conversion, exact also at 180 degrees)."""
    R = np.asarray(R, dtype=np.float64)
    q = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat(canonical=True)
    return q.reshape(R.shape[:-2] + (4,))


def _z_to_direction_quaternion(d: np.ndarray) -> np.ndarray:
    """Quaternions (x, y, z, w) rotating +z onto the unit vectors ``d`` (..., 3)."""
    z = np.array([0.0, 0.0, 1.0])
    xyz = np.cross(np.broadcast_to(z, d.shape), d)
    w = 1.0 + d[..., 2]
    q = np.concatenate([xyz, w[..., None]], axis=-1)
    flipped = w < 1e-9  # d = -z: half a turn about x
    q[flipped] = (1.0, 0.0, 0.0, 0.0)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def capsules_from_segments(p0: Any, p1: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments ``p0``, ``p1`` (..., 3) -> Capsules3D ``(lengths, translations, quaternions)``."""
    a = np.asarray(p0, dtype=np.float64)
    b = np.asarray(p1, dtype=np.float64)
    d = b - a
    length = np.linalg.norm(d, axis=-1)
    unit = np.where(length[..., None] > 1e-12, d / np.maximum(length, 1e-12)[..., None], [0, 0, 1])
    return length, a, _z_to_direction_quaternion(unit)
