"""Loading MMM motion files (legacy layout and MMM 2.0) and writing the legacy layout.

Legacy layout (KIT database downloads up to 2016)::

    <MMM>
      <Motion name="subject_id_1229">
        <Model><File>mmm.xml</File></Model>
        <ModelProcessorConfig type="Winter">
          <Height>1.83</Height><Mass>100</Mass>           metres, kg
        </ModelProcessorConfig>
        <JointOrder><Joint name="BLNx_joint"/> ... </JointOrder>
        <MotionFrames>
          <MotionFrame>
            <Timestep>0</Timestep>                 seconds
            <RootPosition>x y z</RootPosition>     millimetres
            <RootRotation>a b c</RootRotation>     rad, R = Rz(c) Ry(b) Rx(a)
            <JointPosition>q1 ... qJ</JointPosition>  rad, in JointOrder order
            (<JointVelocity>, <JointAcceleration>: ignored)
          </MotionFrame> ...

MMM 2.0 layout::

    <MMM version="2.0">
      <Motion name="subject_id_3">
        <Model path=".../mmm.xml">
          <ModelProcessorConfig type="Winter">
            <Height>1.8</Height><Mass>100</Mass>
          </ModelProcessorConfig>
        </Model>
        <Sensors>
          <Sensor type="ModelPose"><Configuration/><Data>
            <Measurement timestep="0"><RootPosition>..</RootPosition><RootRotation>..</RootRotation>
          ...
          <Sensor type="Kinematic"><Configuration><Joint name=".."/>...</Configuration><Data>
            <Measurement timestep="0"><JointPosition>..</JointPosition></Measurement> ...

Several Kinematic sensors are merged into one joint set (columns in sensor order) on the
timestamps that all sensors (ModelPose included) share. Other sensor types are ignored.

A file may hold several ``<Motion>`` elements (e.g. an object next to the subject); without
``motion_name`` the loader picks the human one: the motion whose model is ``mmm.xml`` with the
most joints.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import reduce
from itertools import chain
from pathlib import Path

import numpy as np
from lxml import etree

from geodesic_transfer.errors import MotionError
from geodesic_transfer.files import write_atomic
from geodesic_transfer.motion.types import (
    Motion,
    matrix_to_root_angles,
    root_angles_to_matrix,
)

__all__ = [
    "load_motion",
    "write_motion_legacy",
    "list_motions",
    "MotionWarning",
    "MAX_REPAIR_FRACTION",
    "MAX_REPAIR_RUN",
]

#: ``repair_nan=True`` interpolates at most this fraction of all frames ...
MAX_REPAIR_FRACTION = 0.05
#: ... in runs of at most this many consecutive frames.
MAX_REPAIR_RUN = 10

_MM_PER_M = 1000.0
_TIME_KEY_SCALE = 1e6  # MMM 2.0 sensors are aligned on timestamps rounded to 1 microsecond


class MotionWarning(UserWarning):
    """A motion file was loaded with a change: NaN frames repaired or frames dropped."""


# ---------------------------------------------------------------------------------------- XML


def _parse_xml(path: Path) -> etree._Element:
    if path.suffix.lower() == ".c3d":
        xml = path.with_suffix(".xml")
        raise MotionError(
            f"{path} is a C3D marker file, not an MMM motion; pass the MMM XML motion of the same "
            f"recording{f' ({xml})' if xml.exists() else ' (KIT converts C3D markers to an MMM XML file)'}. "
            "The markers themselves are read by geodesic_transfer.motion.load_c3d_markers (validation only)."
        )
    parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=True)
    try:
        tree = etree.parse(str(path), parser)
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if exc.lineno is not None else "?"
        col = exc.position[1] if getattr(exc, "position", None) else "?"
        raise MotionError(
            f"{path}: malformed XML at line {line}, column {col}: {exc.msg}. An MMM motion file "
            "must be well-formed XML; fix the file at that line (typically an unclosed or "
            "mismatched tag, or a truncated download) or download it again."
        ) from exc
    except OSError as exc:
        raise MotionError(
            f"{path}: cannot read the motion file ({exc}); give the path of an existing, readable MMM XML file."
        ) from exc
    root = tree.getroot()
    if root.tag != "MMM":
        raise MotionError(
            f"{path}: the root element is <{root.tag}> (line {root.sourceline}), expected <MMM>; "
            "give an MMM motion file (legacy or MMM 2.0 layout) from the KIT database."
        )
    return root


def _elements(parent: etree._Element, tag: str) -> list[etree._Element]:
    return list(parent.iterchildren(tag))


def _require(parent: etree._Element, tag: str, src: Path, where: str, hint: str) -> etree._Element:
    el = parent.find(tag)
    if el is None:
        raise MotionError(f"{src}: missing required element <{tag}> in {where} (line {parent.sourceline}); {hint}")
    return el


def _float_text(el: etree._Element, src: Path, what: str, hint: str) -> float:
    text = (el.text or "").strip()
    try:
        return float(text)
    except ValueError:
        raise MotionError(
            f"{src}: <{el.tag}> at line {el.sourceline} holds {text!r}, expected one number ({what}); {hint}"
        ) from None


def _parse_rows(
    texts: Sequence[str | None],
    elements: Sequence[etree._Element],
    width: int,
    src: Path,
    tag: str,
    row_label: str,
    expected: str,
) -> np.ndarray:
    """Parse whitespace-separated numbers, one row per element, into a ``(N, width)`` array."""
    parts = [(t or "").split() for t in texts]
    lengths = np.fromiter((len(p) for p in parts), dtype=np.int64, count=len(parts))
    bad = np.flatnonzero(lengths != width)
    if bad.size:
        i = int(bad[0])
        more = f" ({bad.size} rows are wrong, first ones: {bad[:10].tolist()})" if bad.size > 1 else ""
        raise MotionError(
            f"{src}: <{tag}> of {row_label} {i} (line {elements[i].sourceline}) has {lengths[i]} "
            f"values, expected {width} ({expected}){more}; fix or drop that {row_label} so every "
            f"<{tag}> has exactly {width} values."
        )
    try:
        flat = np.array(list(chain.from_iterable(parts)), dtype=np.float64)
    except ValueError:
        for i, p in enumerate(parts):
            for tok in p:
                try:
                    float(tok)
                except ValueError:
                    raise MotionError(
                        f"{src}: <{tag}> of {row_label} {i} (line {elements[i].sourceline}) holds "
                        f"{tok!r}, which is not a number; only decimal numbers (and 'nan' for a "
                        "missing value) are allowed: fix that value."
                    ) from None
        raise  # pragma: no cover - np.array failed but every token parses
    return flat.reshape(len(parts), width)


# ---------------------------------------------------------------------------------------- data


@dataclass
class _Raw:
    """What a reader extracts from one ``<Motion>``; root position still in mm, angles in rad."""

    timestamps: np.ndarray  # (T,)
    root_position_mm: np.ndarray  # (T, 3)
    root_angles: np.ndarray  # (T, 3)
    joint_names: tuple[str, ...]
    joint_positions: np.ndarray  # (T, J)
    time_lines: np.ndarray  # (T,) source line of frame t's timestamp
    position_lines: np.ndarray  # (T,) source line of frame t's RootPosition
    rotation_lines: np.ndarray  # (T,) source line of frame t's RootRotation
    joint_lines: np.ndarray  # (T, J) source line of the element holding frame t's joint j
    row_label: str  # "frame" / "measurement"


@dataclass
class _Candidate:
    element: etree._Element
    name: str
    layout: str  # "legacy" / "mmm2"
    is_mmm_model: bool
    num_joints: int


def _model_is_mmm(motion: etree._Element) -> bool:
    model = motion.find("Model")
    if model is None:
        return False
    ref = model.get("path")
    if ref is None:
        f = model.find("File")
        ref = f.text if f is not None else None
    return bool(ref) and Path(ref.strip()).name.lower() == "mmm.xml"


def _describe_motion(motion: etree._Element, src: Path) -> _Candidate:
    name = motion.get("name", "")
    if motion.find("MotionFrames") is not None:
        order = motion.find("JointOrder")
        n = len(_elements(order, "Joint")) if order is not None else 0
        return _Candidate(motion, name, "legacy", _model_is_mmm(motion), n)
    sensors = motion.find("Sensors")
    if sensors is not None:
        n = 0
        for s in _elements(sensors, "Sensor"):
            if s.get("type") == "Kinematic":
                conf = s.find("Configuration")
                if conf is not None:
                    n += len(_elements(conf, "Joint"))
        return _Candidate(motion, name, "mmm2", _model_is_mmm(motion), n)
    raise MotionError(
        f"{src}: <Motion name={name!r}> at line {motion.sourceline} has neither <MotionFrames> "
        "(legacy layout) nor <Sensors> (MMM 2.0 layout); give a complete MMM motion file."
    )


def _candidates(root: etree._Element, src: Path) -> list[_Candidate]:
    motions = _elements(root, "Motion")
    if not motions:
        raise MotionError(
            f"{src}: the <MMM> element (line {root.sourceline}) contains no <Motion> element; "
            "give an MMM motion file with at least one <Motion>."
        )
    return [_describe_motion(m, src) for m in motions]


def _listing(cands: Sequence[_Candidate]) -> str:
    return ", ".join(
        f"{c.name!r} (line {c.element.sourceline}, {c.layout}, {c.num_joints} joints"
        f"{', MMM model' if c.is_mmm_model else ''})"
        for c in cands
    )


def _select(cands: list[_Candidate], src: Path, motion_name: str | None) -> _Candidate:
    if motion_name is not None:
        hits = [c for c in cands if c.name == motion_name]
        if not hits:
            raise MotionError(
                f"{src}: no <Motion> named {motion_name!r}; the file has {_listing(cands)}. "
                "Pass one of those names as motion_name=, or leave it out to pick the human motion."
            )
        if len(hits) > 1:
            raise MotionError(
                f"{src}: {len(hits)} <Motion> elements are named {motion_name!r} "
                f"({_listing(hits)}); names must be unique to select by name: rename one."
            )
        return hits[0]
    if len(cands) == 1:
        return cands[0]
    best = max((c.is_mmm_model, c.num_joints) for c in cands)
    top = [c for c in cands if (c.is_mmm_model, c.num_joints) == best]
    if len(top) > 1:
        raise MotionError(
            f"{src}: cannot tell which <Motion> is the human subject: {_listing(top)} all have an "
            f"equal claim; pass motion_name= with one of those names."
        )
    return top[0]


def list_motions(path: str | os.PathLike[str]) -> list[tuple[str, str, int]]:
    """``(name, layout, number of joints)`` of every ``<Motion>`` in the file, in file order."""
    src = Path(path)
    return [(c.name, c.layout, c.num_joints) for c in _candidates(_parse_xml(src), src)]


# ---------------------------------------------------------------------------------------- subject


def _child_ci(parent: etree._Element, tag: str) -> etree._Element | None:
    low = tag.lower()
    for ch in parent:
        if isinstance(ch.tag, str) and ch.tag.lower() == low:
            return ch
    return None


def _read_subject(motion: etree._Element, src: Path, layout: str) -> tuple[float, float]:
    model = motion.find("Model")
    configs = []
    # canonical place first: legacy <Motion>/<ModelProcessorConfig>, MMM 2.0 <Model>/<...>
    places = [motion, model] if layout == "legacy" else [model, motion]
    for parent in places:
        if parent is not None:
            configs.extend(_elements(parent, "ModelProcessorConfig"))
    expected = (
        "<Motion>/<ModelProcessorConfig type='Winter'>/<Height>"
        if layout == "legacy"
        else "<Motion>/<Model>/<ModelProcessorConfig type='Winter'>/<Height>"
    )
    height_el = mass_el = None
    for conf in configs:
        height_el = height_el if height_el is not None else _child_ci(conf, "Height")
        mass_el = mass_el if mass_el is not None else _child_ci(conf, "Mass")
    if height_el is None:
        raise MotionError(
            f"{src}: the subject height is missing: expected {expected} (in metres) in the motion "
            f"at line {motion.sourceline}; add it, e.g. <Height>1.80</Height>, with the subject's "
            "height from the database's subject page."
        )
    height = _float_text(height_el, src, "subject height in metres", "write e.g. 1.83.")
    if not (np.isfinite(height) and 0.3 <= height <= 3.0):
        unit = " (that looks like millimetres or centimetres)" if height > 3.0 else ""
        raise MotionError(
            f"{src}: <Height> at line {height_el.sourceline} is {height!r}{unit}; the subject "
            "height must be in metres between 0.3 and 3.0: write e.g. 1.83."
        )
    if mass_el is None:
        raise MotionError(
            f"{src}: the subject mass is missing: expected <Mass> (kg) next to the <Height> at "
            f"line {height_el.sourceline}; add it, e.g. <Mass>100</Mass> (the KIT database's "
            "placeholder)."
        )
    mass = _float_text(mass_el, src, "subject mass in kg", "write e.g. 100.")
    if not (np.isfinite(mass) and mass > 0):
        raise MotionError(
            f"{src}: <Mass> at line {mass_el.sourceline} is {mass!r}; the subject mass must be a "
            "positive number of kilograms: write e.g. 100."
        )
    return height, mass


# ---------------------------------------------------------------------------------------- readers


def _joint_names(parent: etree._Element, src: Path, where: str) -> tuple[str, ...]:
    names: list[str] = []
    seen: dict[str, int] = {}
    for j in _elements(parent, "Joint"):
        n = j.get("name")
        if not n:
            raise MotionError(
                f"{src}: <Joint> at line {j.sourceline} in {where} has no name attribute; every "
                "joint needs one, e.g. <Joint name='RSx_joint'/>."
            )
        if n in seen:
            raise MotionError(
                f"{src}: joint {n!r} is listed twice in {where} (lines {seen[n]} and "
                f"{j.sourceline}); joint names must be unique: remove the duplicate."
            )
        seen[n] = j.sourceline
        names.append(n)
    return tuple(names)


def _read_legacy(motion: etree._Element, src: Path) -> _Raw:
    order = _require(
        motion,
        "JointOrder",
        src,
        "<Motion>",
        "the legacy layout lists the joints as <JointOrder><Joint name='..'/>...</JointOrder>.",
    )
    names = _joint_names(order, src, f"<JointOrder> (line {order.sourceline})")
    frames_el = motion.find("MotionFrames")
    frames = _elements(frames_el, "MotionFrame")
    if not frames:
        raise MotionError(
            f"{src}: <MotionFrames> at line {frames_el.sourceline} has no <MotionFrame>; a motion "
            "needs at least one frame: give a complete motion file."
        )
    tags = ["Timestep", "RootPosition", "RootRotation"] + (["JointPosition"] if names else [])
    cols: dict[str, list[etree._Element]] = {t: [] for t in tags}
    for i, fr in enumerate(frames):
        for t in tags:
            el = fr.find(t)
            if el is None:
                raise MotionError(
                    f"{src}: <MotionFrame> {i} (line {fr.sourceline}) has no <{t}>; every frame "
                    f"needs {', '.join('<' + x + '>' for x in tags)}: fix or drop that frame."
                )
            cols[t].append(el)

    def lines(tag: str) -> np.ndarray:
        return np.fromiter((e.sourceline for e in cols[tag]), dtype=np.int64, count=len(frames))

    def rows(tag: str, width: int, expected: str) -> np.ndarray:
        els = cols[tag]
        return _parse_rows([e.text for e in els], els, width, src, tag, "frame", expected)

    ts = rows("Timestep", 1, "the time in seconds")[:, 0]
    pos = rows("RootPosition", 3, "x y z in millimetres")
    ang = rows("RootRotation", 3, "three angles a b c in rad")
    if names:
        q = rows(
            "JointPosition",
            len(names),
            f"one angle per joint of <JointOrder> at line {order.sourceline}",
        )
    else:
        q = np.zeros((len(frames), 0))
    q_lines = lines("JointPosition") if names else np.zeros(len(frames), dtype=np.int64)
    return _Raw(
        ts,
        pos,
        ang,
        names,
        q,
        time_lines=lines("Timestep"),
        position_lines=lines("RootPosition"),
        rotation_lines=lines("RootRotation"),
        joint_lines=np.repeat(q_lines[:, None], len(names), 1),
        row_label="frame",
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
    data = _require(
        sensor,
        "Data",
        src,
        f"<Sensor type={kind!r}>",
        "a sensor keeps its values as <Data><Measurement timestep='..'>...</Measurement></Data>.",
    )
    meas = _elements(data, "Measurement")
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
    ts = _parse_rows(texts, meas, 1, src, "Measurement timestep", "measurement", "the time in seconds")[:, 0]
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
    values = _parse_rows([e.text for e in els], els, width, src, tag, "measurement", expected)
    return values, np.fromiter((e.sourceline for e in els), dtype=np.int64, count=len(els))


def _read_mmm2(motion: etree._Element, src: Path) -> _Raw:
    sensors_el = motion.find("Sensors")
    sensors = _elements(sensors_el, "Sensor")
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
    _check_timestamps(pose.timestamps, pose.lines, src, "the ModelPose sensor", "measurement")
    pos, pos_lines = _child_rows(pose, "RootPosition", 3, src, "x y z in millimetres")
    ang, ang_lines = _child_rows(pose, "RootRotation", 3, src, "three angles a b c in rad")

    kin: list[tuple[_Sensor, tuple[str, ...], np.ndarray, np.ndarray]] = []
    owner: dict[str, int] = {}
    for s in kinematic:
        conf = _require(
            s,
            "Configuration",
            src,
            f"<Sensor type='Kinematic'> (line {s.sourceline})",
            "it lists the joints as <Configuration><Joint name='..'/>...</Configuration>.",
        )
        names = _joint_names(conf, src, f"<Configuration> (line {conf.sourceline})")
        for n in names:
            if n in owner:
                raise MotionError(
                    f"{src}: joint {n!r} appears in two Kinematic sensors (lines {owner[n]} and "
                    f"{s.sourceline}); each joint may come from one sensor only: remove it from "
                    "one of them."
                )
            owner[n] = s.sourceline
        sensor = _read_sensor(s, src)
        _check_timestamps(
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
        k = np.rint(s.timestamps * _TIME_KEY_SCALE).astype(np.int64)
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
    return _Raw(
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


# ---------------------------------------------------------------------------------------- checks


def _check_timestamps(ts: np.ndarray, lines: np.ndarray, src: Path, where: str, label: str) -> None:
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


def _check_values(raw: _Raw, src: Path, repair_nan: bool) -> None:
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


# ---------------------------------------------------------------------------------------- API


def load_motion(
    path: str | os.PathLike[str],
    *,
    repair_nan: bool = False,
    motion_name: str | None = None,
) -> Motion:
    """Load a human motion from an MMM XML file (legacy layout or MMM 2.0).

    Root positions are converted from mm to metres; root rotations become matrices
    ``R = Rz(c) Ry(b) Rx(a)`` from the three ``RootRotation`` angles ``(a, b, c)``.

    Args:
        path: the ``.xml`` file.
        repair_nan: interpolate NaN values linearly in time per channel when at most
            ``MAX_REPAIR_FRACTION`` of the frames are affected in runs of at most
            ``MAX_REPAIR_RUN`` frames; a :class:`MotionWarning` names the repaired frames.
        motion_name: the ``name`` of the ``<Motion>`` to load; by default the human one (model
            ``mmm.xml``, most joints).

    Raises:
        MotionError: malformed XML (with the parser's line), missing elements, wrong vector
            lengths, non-increasing or duplicated timestamps, NaN/inf values, missing height.
    """
    src = Path(path)
    root = _parse_xml(src)
    cand = _select(_candidates(root, src), src, motion_name)
    motion_el = cand.element
    height, mass = _read_subject(motion_el, src, cand.layout)
    if cand.layout == "legacy":
        raw = _read_legacy(motion_el, src)
        _check_timestamps(raw.timestamps, raw.time_lines, src, "<MotionFrames>", "frame")
    else:
        raw = _read_mmm2(motion_el, src)
    _check_values(raw, src, repair_nan)
    return Motion(
        source=str(src),
        timestamps=raw.timestamps,
        root_position=raw.root_position_mm / _MM_PER_M,
        root_rotation=root_angles_to_matrix(raw.root_angles),
        joint_names=raw.joint_names,
        joint_positions=raw.joint_positions,
        subject_height=height,
        subject_mass=mass,
        name=cand.name,
    )


def _fmt(values: np.ndarray) -> str:
    # repr() of a Python float is the shortest string that parses back to the same float
    return " ".join(map(repr, np.asarray(values, dtype=np.float64).ravel().tolist()))


def write_motion_legacy(
    motion: Motion,
    path: str | os.PathLike[str],
    *,
    motion_name: str | None = None,
    model_file: str = "mmm.xml",
    comment: str | None = None,
) -> Path:
    """Write ``motion`` in the legacy MMM layout, atomically (temp file + ``os.replace``).

    Root position is written in mm, the root rotation as the angles ``(a, b, c)`` of
    ``R = Rz(c) Ry(b) Rx(a)``, all numbers with round-trip precision, so that
    ``load_motion(write_motion_legacy(m, p))`` reproduces ``m`` to ~1e-12. ``JointVelocity`` and
    ``JointAcceleration`` are not written (they are zeros in the database files). The motion
    name is ``motion_name``, else ``motion.name``, else ``'subject'``. ``comment`` (e.g. a
    provenance note) is written as an XML comment at the top of ``<MMM>``.

    Returns the path written.
    """
    if not isinstance(motion, Motion):
        raise MotionError(
            f"write_motion_legacy needs a Motion, got {type(motion).__name__}; load one with "
            "load_motion or build a Motion(...)."
        )
    dst = Path(path)
    parent = dst.parent if str(dst.parent) else Path(".")
    if not parent.is_dir():
        raise MotionError(f"{dst}: the directory {parent} does not exist; create it first or write elsewhere.")
    name = motion_name or motion.name or "subject"
    angles = matrix_to_root_angles(motion.root_rotation)
    pos_mm = motion.root_position * _MM_PER_M

    mmm = etree.Element("MMM")
    if comment is not None:
        if "--" in comment or comment.endswith("-"):
            raise MotionError(
                f"comment {comment!r} contains '--' or ends with '-', which XML comments cannot "
                "hold; rephrase it without double hyphens."
            )
        mmm.append(etree.Comment(f" {comment} "))
    m = etree.SubElement(mmm, "Motion", name=name)
    model = etree.SubElement(m, "Model")
    etree.SubElement(model, "File").text = model_file
    conf = etree.SubElement(m, "ModelProcessorConfig", type="Winter")
    etree.SubElement(conf, "Height").text = repr(float(motion.subject_height))
    etree.SubElement(conf, "Mass").text = repr(float(motion.subject_mass))
    order = etree.SubElement(m, "JointOrder")
    for jn in motion.joint_names:
        etree.SubElement(order, "Joint", name=jn)
    frames = etree.SubElement(m, "MotionFrames")
    for i in range(motion.num_frames):
        fr = etree.SubElement(frames, "MotionFrame")
        etree.SubElement(fr, "Timestep").text = repr(float(motion.timestamps[i]))
        etree.SubElement(fr, "RootPosition").text = _fmt(pos_mm[i])
        etree.SubElement(fr, "RootRotation").text = _fmt(angles[i])
        if motion.num_joints:
            etree.SubElement(fr, "JointPosition").text = _fmt(motion.joint_positions[i])
    data = etree.tostring(mmm, xml_declaration=True, encoding="UTF-8", pretty_print=True)

    write_atomic(dst, data)
    return dst
