"""Loading MMM motion files (legacy layout and MMM 2.0): the file's motions, the choice of
one, and :func:`load_motion`. The readers are :mod:`.mmm_legacy` and :mod:`.mmm2` (their
shared parts :mod:`.mmm_parse`), the checks and NaN repair :mod:`.mmm_checks`, the writer
:mod:`.mmm_writer`.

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
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from geodesic_transfer.errors import MotionError
from geodesic_transfer.motion.mmm2 import read_mmm2
from geodesic_transfer.motion.mmm_checks import check_timestamps, check_values
from geodesic_transfer.motion.mmm_legacy import read_legacy
from geodesic_transfer.motion.mmm_parse import (
    MM_PER_M,
    elements,
    parse_xml,
    read_subject,
)
from geodesic_transfer.motion.types import Motion, root_angles_to_matrix

__all__ = ["list_motions", "load_motion"]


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
        n = len(elements(order, "Joint")) if order is not None else 0
        return _Candidate(motion, name, "legacy", _model_is_mmm(motion), n)
    sensors = motion.find("Sensors")
    if sensors is not None:
        n = 0
        for s in elements(sensors, "Sensor"):
            if s.get("type") == "Kinematic":
                conf = s.find("Configuration")
                if conf is not None:
                    n += len(elements(conf, "Joint"))
        return _Candidate(motion, name, "mmm2", _model_is_mmm(motion), n)
    raise MotionError(
        f"{src}: <Motion name={name!r}> at line {motion.sourceline} has neither <MotionFrames> "
        "(legacy layout) nor <Sensors> (MMM 2.0 layout); give a complete MMM motion file."
    )


def _candidates(root: etree._Element, src: Path) -> list[_Candidate]:
    motions = elements(root, "Motion")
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
    return [(c.name, c.layout, c.num_joints) for c in _candidates(parse_xml(src), src)]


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
    root = parse_xml(src)
    cand = _select(_candidates(root, src), src, motion_name)
    motion_el = cand.element
    height, mass = read_subject(motion_el, src, cand.layout)
    if cand.layout == "legacy":
        raw = read_legacy(motion_el, src)
        check_timestamps(raw.timestamps, raw.time_lines, src, "<MotionFrames>", "frame")
    else:
        raw = read_mmm2(motion_el, src)
    check_values(raw, src, repair_nan)
    return Motion(
        source=str(src),
        timestamps=raw.timestamps,
        root_position=raw.root_position_mm / MM_PER_M,
        root_rotation=root_angles_to_matrix(raw.root_angles),
        joint_names=raw.joint_names,
        joint_positions=raw.joint_positions,
        subject_height=height,
        subject_mass=mass,
        name=cand.name,
    )
