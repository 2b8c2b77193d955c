"""The reader of the MMM 2.0 layout (``<Sensors>``: one ModelPose and Kinematic sensors,
merged on their shared timestamps; see :mod:`~geodesic_transfer.motion.mmm_xml`)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import reduce
from pathlib import Path

import numpy as np
from lxml import etree

from geodesic_transfer.errors import MotionError
from geodesic_transfer.motion.mmm_checks import check_timestamps
from geodesic_transfer.motion.mmm_parse import (
    TIME_KEY_SCALE,
    MotionWarning,
    RawMotion,
    elements,
    parse_rows,
    read_joint_names,
    require,
)


@dataclass
class _Sensor:
    kind: str
    element: etree._Element
    measurements: list[etree._Element]
    timestamps: np.ndarray
    lines: np.ndarray


def _read_sensor(sensor: etree._Element, src: Path) -> _Sensor:
    kind = sensor.get("type", "")
    data = require(
        sensor,
        "Data",
        src,
        f"<Sensor type={kind!r}>",
        "a sensor keeps its values as <Data><Measurement timestep='..'>...</Measurement></Data>.",
    )
    meas = elements(data, "Measurement")
    if not meas:
        raise MotionError(
            f"{src}: <Data> of <Sensor type={kind!r}> at line {data.sourceline} has no "
            "<Measurement>; give at least one measurement per sensor."
        )
    texts = []
    for i, m in enumerate(meas):
        t = m.get("timestep")
        if t is None:
            raise MotionError(
                f"{src}: <Measurement> {i} of <Sensor type={kind!r}> (line {m.sourceline}) has no "
                "timestep attribute; write it as <Measurement timestep='0.01'>."
            )
        texts.append(t)
    ts = parse_rows(texts, meas, 1, src, "Measurement timestep", "measurement", "the time in seconds")[:, 0]
    lines = np.fromiter((m.sourceline for m in meas), dtype=np.int64, count=len(meas))
    return _Sensor(kind, sensor, meas, ts, lines)


def _child_rows(sensor: _Sensor, tag: str, width: int, src: Path, expected: str) -> tuple[np.ndarray, np.ndarray]:
    els = []
    for i, m in enumerate(sensor.measurements):
        el = m.find(tag)
        if el is None:
            raise MotionError(
                f"{src}: <Measurement> {i} of <Sensor type={sensor.kind!r}> (line {m.sourceline}) "
                f"has no <{tag}>; every measurement of this sensor needs one: fix or drop it."
            )
        els.append(el)
    values = parse_rows([e.text for e in els], els, width, src, tag, "measurement", expected)
    return values, np.fromiter((e.sourceline for e in els), dtype=np.int64, count=len(els))


def read_mmm2(motion: etree._Element, src: Path) -> RawMotion:
    sensors_el = motion.find("Sensors")
    sensors = elements(sensors_el, "Sensor")
    poses = [s for s in sensors if s.get("type") == "ModelPose"]
    kinematic = [s for s in sensors if s.get("type") == "Kinematic"]
    if not poses:
        raise MotionError(
            f"{src}: missing required <Sensor type='ModelPose'> in <Sensors> (line "
            f"{sensors_el.sourceline}); MMM 2.0 stores the root pose in that sensor: give a motion "
            "file that has it."
        )
    if len(poses) > 1:
        raise MotionError(
            f"{src}: {len(poses)} ModelPose sensors (lines "
            f"{', '.join(str(p.sourceline) for p in poses)}); one root pose per motion is allowed: "
            "remove the extra sensors."
        )
    if not kinematic:
        raise MotionError(
            f"{src}: missing required <Sensor type='Kinematic'> in <Sensors> (line "
            f"{sensors_el.sourceline}); MMM 2.0 stores the joint angles in that sensor: give a "
            "human motion file that has it."
        )
    pose = _read_sensor(poses[0], src)
    check_timestamps(pose.timestamps, pose.lines, src, "the ModelPose sensor", "measurement")
    pos, pos_lines = _child_rows(pose, "RootPosition", 3, src, "x y z in millimetres")
    ang, ang_lines = _child_rows(pose, "RootRotation", 3, src, "three angles a b c in rad")

    kin: list[tuple[_Sensor, tuple[str, ...], np.ndarray, np.ndarray]] = []
    owner: dict[str, int] = {}
    for s in kinematic:
        conf = require(
            s,
            "Configuration",
            src,
            f"<Sensor type='Kinematic'> (line {s.sourceline})",
            "it lists the joints as <Configuration><Joint name='..'/>...</Configuration>.",
        )
        names = read_joint_names(conf, src, f"<Configuration> (line {conf.sourceline})")
        for n in names:
            if n in owner:
                raise MotionError(
                    f"{src}: joint {n!r} appears in two Kinematic sensors (lines {owner[n]} and "
                    f"{s.sourceline}); each joint may come from one sensor only: remove it from "
                    "one of them."
                )
            owner[n] = s.sourceline
        sensor = _read_sensor(s, src)
        check_timestamps(
            sensor.timestamps, sensor.lines, src, f"the Kinematic sensor at line {s.sourceline}", "measurement"
        )
        q, q_lines = _child_rows(
            sensor,
            "JointPosition",
            len(names),
            src,
            f"one angle per joint of <Configuration> at line {conf.sourceline}",
        )
        kin.append((sensor, names, q, q_lines))

    all_sensors = [pose] + [k[0] for k in kin]
    keys = []
    for s in all_sensors:
        k = np.rint(s.timestamps * TIME_KEY_SCALE).astype(np.int64)
        if np.any(np.diff(k) <= 0):
            i = int(np.argmax(np.diff(k) <= 0))
            raise MotionError(
                f"{src}: measurements {i} and {i + 1} of the {s.kind} sensor (lines "
                f"{s.lines[i]}, {s.lines[i + 1]}) have timesteps {float(s.timestamps[i])!r} "
                f"and {float(s.timestamps[i + 1])!r} s, less than 1 microsecond apart; timesteps "
                "must be distinct: drop the duplicate."
            )
        keys.append(k)
    common = reduce(np.intersect1d, keys)
    if common.size == 0:
        raise MotionError(
            f"{src}: the ModelPose and Kinematic sensors share no timestep (ModelPose "
            f"{float(pose.timestamps[0])!r}..{float(pose.timestamps[-1])!r} s); the sensors must "
            "be recorded on a common clock: give a synchronized MMM 2.0 file."
        )
    dropped = [(s, len(k) - common.size) for s, k in zip(all_sensors, keys, strict=True) if len(k) != common.size]
    if dropped:
        warnings.warn(
            f"{src}: the sensors do not share all timesteps; kept the {common.size} common ones "
            "and dropped "
            + ", ".join(f"{n} measurement(s) of the {s.kind} sensor at line {s.element.sourceline}" for s, n in dropped)
            + ".",
            MotionWarning,
            stacklevel=3,
        )
    idx = [np.searchsorted(k, common) for k in keys]
    ip = idx[0]
    joint_names: list[str] = []
    q_cols: list[np.ndarray] = []
    line_cols: list[np.ndarray] = []
    for (_, names, q, q_lines), ik in zip(kin, idx[1:], strict=True):
        joint_names.extend(names)
        q_cols.append(q[ik])
        line_cols.append(np.repeat(q_lines[ik][:, None], len(names), 1))
    T = common.size
    return RawMotion(
        timestamps=pose.timestamps[ip],
        root_position_mm=pos[ip],
        root_angles=ang[ip],
        joint_names=tuple(joint_names),
        joint_positions=np.hstack(q_cols) if q_cols else np.zeros((T, 0)),
        time_lines=pose.lines[ip],
        position_lines=pos_lines[ip],
        rotation_lines=ang_lines[ip],
        joint_lines=np.hstack(line_cols) if line_cols else np.zeros((T, 0), dtype=np.int64),
        row_label="measurement",
    )
