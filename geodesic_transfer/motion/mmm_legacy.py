"""The reader of the legacy MMM layout (KIT database downloads up to 2016; see
:mod:`~geodesic_transfer.motion.mmm_xml` for the layout)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from lxml import etree

from geodesic_transfer.errors import MotionError
from geodesic_transfer.motion.mmm_parse import (
    RawMotion,
    elements,
    parse_rows,
    read_joint_names,
    require,
)


def read_legacy(motion: etree._Element, src: Path) -> RawMotion:
    order = require(
        motion,
        "JointOrder",
        src,
        "<Motion>",
        "the legacy layout lists the joints as <JointOrder><Joint name='..'/>...</JointOrder>.",
    )
    names = read_joint_names(order, src, f"<JointOrder> (line {order.sourceline})")
    frames_el = motion.find("MotionFrames")
    frames = elements(frames_el, "MotionFrame")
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
        return parse_rows([e.text for e in els], els, width, src, tag, "frame", expected)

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
    return RawMotion(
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
