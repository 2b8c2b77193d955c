"""The parts of MMM XML reading that both layouts share: parsing with source lines, required
children, rows of numbers, the subject's height and mass, joint lists, and what a reader
returns (:class:`RawMotion`, root position still in mm)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import chain
from pathlib import Path

import numpy as np
from lxml import etree

from geodesic_transfer.errors import MotionError

MM_PER_M = 1000.0
TIME_KEY_SCALE = 1e6  # MMM 2.0 sensors are aligned on timestamps rounded to 1 microsecond


class MotionWarning(UserWarning):
    """A motion file was loaded with a change: NaN frames repaired or frames dropped."""


def parse_xml(path: Path) -> etree._Element:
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


def elements(parent: etree._Element, tag: str) -> list[etree._Element]:
    return list(parent.iterchildren(tag))


def require(parent: etree._Element, tag: str, src: Path, where: str, hint: str) -> etree._Element:
    el = parent.find(tag)
    if el is None:
        raise MotionError(f"{src}: missing required element <{tag}> in {where} (line {parent.sourceline}); {hint}")
    return el


def float_text(el: etree._Element, src: Path, what: str, hint: str) -> float:
    text = (el.text or "").strip()
    try:
        return float(text)
    except ValueError:
        raise MotionError(
            f"{src}: <{el.tag}> at line {el.sourceline} holds {text!r}, expected one number ({what}); {hint}"
        ) from None


def parse_rows(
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


@dataclass
class RawMotion:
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


def child_ci(parent: etree._Element, tag: str) -> etree._Element | None:
    low = tag.lower()
    for ch in parent:
        if isinstance(ch.tag, str) and ch.tag.lower() == low:
            return ch
    return None


def read_subject(motion: etree._Element, src: Path, layout: str) -> tuple[float, float]:
    model = motion.find("Model")
    configs = []
    # canonical place first: legacy <Motion>/<ModelProcessorConfig>, MMM 2.0 <Model>/<...>
    places = [motion, model] if layout == "legacy" else [model, motion]
    for parent in places:
        if parent is not None:
            configs.extend(elements(parent, "ModelProcessorConfig"))
    expected = (
        "<Motion>/<ModelProcessorConfig type='Winter'>/<Height>"
        if layout == "legacy"
        else "<Motion>/<Model>/<ModelProcessorConfig type='Winter'>/<Height>"
    )
    height_el = mass_el = None
    for conf in configs:
        height_el = height_el if height_el is not None else child_ci(conf, "Height")
        mass_el = mass_el if mass_el is not None else child_ci(conf, "Mass")
    if height_el is None:
        raise MotionError(
            f"{src}: the subject height is missing: expected {expected} (in metres) in the motion "
            f"at line {motion.sourceline}; add it, e.g. <Height>1.80</Height>, with the subject's "
            "height from the database's subject page."
        )
    height = float_text(height_el, src, "subject height in metres", "write e.g. 1.83.")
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
    mass = float_text(mass_el, src, "subject mass in kg", "write e.g. 100.")
    if not (np.isfinite(mass) and mass > 0):
        raise MotionError(
            f"{src}: <Mass> at line {mass_el.sourceline} is {mass!r}; the subject mass must be a "
            "positive number of kilograms: write e.g. 100."
        )
    return height, mass


def read_joint_names(parent: etree._Element, src: Path, where: str) -> tuple[str, ...]:
    names: list[str] = []
    seen: dict[str, int] = {}
    for j in elements(parent, "Joint"):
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
