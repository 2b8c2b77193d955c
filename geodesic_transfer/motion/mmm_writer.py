"""Writing a :class:`~geodesic_transfer.motion.types.Motion` in the legacy MMM layout."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from lxml import etree

from geodesic_transfer.errors import MotionError
from geodesic_transfer.files import write_atomic
from geodesic_transfer.motion.mmm_parse import (
    MM_PER_M,
)
from geodesic_transfer.motion.types import Motion, matrix_to_root_angles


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
    pos_mm = motion.root_position * MM_PER_M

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
