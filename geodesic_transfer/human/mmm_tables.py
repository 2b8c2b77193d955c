"""The MMM reference model's published anthropometric facts, encoded by this project.

Everything here is data (no code reads ``mmm.xml`` at run time). Values are for a body of
height L = 1 m and mass M = 1 kg; :mod:`geodesic_transfer.human.mmm_arm` scales lengths by the
subject's height L, masses by M and inertias by M L^2.

Sources
-------
* Segment lengths: the MMM documentation page "MMM Reference Model"
  (https://mmm.humanoids.kit.edu/referencemodel.html), which follows D. A. Winter,
  *Biomechanics and Motor Control of Human Movement* (example there: L = 1.70 m gives an upper
  arm of 0.188 * 1.70 = 31.96 cm). Transcribed in ``shared/reference/mmm_reference_model.md`` s. 1.
* Masses (fractions of body mass), CoM positions, inertia diagonals, joint axes, chain order,
  joint limits, the TCP transform and the marker offsets: the MMM 2.x reference model file
  ``mmm.xml`` (Winter model; KIT H2T, as re-hosted at github.com/yangsheng11/Masterproject at
  3cfe84b375), transcribed in ``mmm_reference_model.md`` s. 2-3. Tests cross-check every number
  here against that file.
* Database: Mandery et al., "Unifying representations and large-scale whole-body motion
  databases for studying human motion", IEEE T-RO 32(4), 2016; Terlemez et al., Humanoids 2014.

Frames (MMM model): every node frame is axis-aligned with the root (pelvis) frame at the zero
configuration: **x = the subject's right (lateral), y = forward (anterior), z = up**. The right
arm lies at +x, the left arm at -x; the arm hangs along -z at q = 0.

Symmetry: the project uses one mirror-symmetric arm: the left side is the right side reflected
in the sagittal plane (x -> -x). ``mmm.xml`` agrees with that to within 0.6 % (its left
shoulder and palm inertias differ from the right ones by up to 0.6 % and 0.15 %; LFRA sits 0.04 mm
further out than RFRA; the right-arm CoMs carry a spurious x = 0.02 mm), so the symmetric values
are the right-arm values of the file with the sub-0.1 mm CoM noise removed (as in the published
table, e.g. upper arm CoM (0, 0, 106) mm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "SOURCE",
    "SEGMENT_LENGTH_FRACTIONS",
    "NodeSpec",
    "SegmentInertia",
    "Marker",
    "TORSO_NODES",
    "RIGHT_ARM_NODES",
    "SEGMENT_INERTIAS",
    "MARKERS",
    "ARM_JOINTS",
    "TORSO_JOINTS",
    "CLAVICLE_JOINTS",
    "TCP_OFFSET",
    "TCP_RPY",
    "side_prefix",
]

SOURCE = (
    "MMM reference model (Winter): https://mmm.humanoids.kit.edu/referencemodel.html and the "
    "MMM 2.x model file mmm.xml; D. A. Winter, Biomechanics and Motor Control of Human Movement."
)

#: Published segment lengths as fractions of body height: name -> (vertical, horizontal).
SEGMENT_LENGTH_FRACTIONS: dict[str, tuple[float, float]] = {
    "floor_to_ankle": (0.039, 0.0),
    "ankle_to_knee": (0.246, 0.0),
    "knee_to_hip": (0.245, 0.0),
    "hip_to_pelvis": (0.040, 0.052),
    "pelvis_to_torso": (0.060, 0.0),
    "torso_to_clavicle": (0.188, 0.087),
    "clavicle_to_shoulder": (0.0, 0.023),
    "upper_arm": (0.188, 0.0),
    "forearm": (0.145, 0.0),
    "hand": (0.108, 0.0),  # wrist to fingertips
    "torso_to_lower_neck": (0.210, 0.0),
    "lower_neck_to_upper_neck": (0.030, 0.0),
    "upper_neck_to_head_tip": (0.130, 0.0),
}

#: ``Hand R TCP`` in the wrist (``Hand R Root`` = RWy) frame of the RIGHT arm, L = 1 m, metres;
#: followed by a roll of 180 deg about x. The left TCP has x negated.
TCP_OFFSET = (-0.015, 0.0, -0.037)
TCP_RPY = (np.pi, 0.0, 0.0)


@dataclass(frozen=True)
class NodeSpec:
    """One node of the model tree (RIGHT side / centre line), lengths in m for L = 1 m.

    ``name`` is the MMM node name (e.g. ``'RSx_joint'``, ``'REsegment_joint'``); the frame of the
    node is ``parent frame @ Trans(offset) @ Rot(axis, q)`` (revolute) or
    ``parent frame @ Trans(offset)`` (fixed). ``limits`` in rad (None for fixed nodes).
    """

    name: str
    parent: str | None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: str | None = None  # "x", "y", "z" for revolute joints, None for fixed nodes
    limits: tuple[float, float] | None = None


# The pelvis/root frame is the MMM ``root_joint`` node (its pose is the motion's RootPosition /
# RootRotation). Torso joint limits are those of mmm.xml (the KIT conversions respect them).
TORSO_NODES: tuple[NodeSpec, ...] = (
    NodeSpec("BPSegment_joint", "root", (0.0, 0.0, 0.040)),
    NodeSpec("BPx_joint", "BPSegment_joint", axis="x", limits=(-0.872665, 0.610865)),
    NodeSpec("BPz_joint", "BPx_joint", axis="z", limits=(-0.785398, 0.785398)),
    NodeSpec("BPy_joint", "BPz_joint", axis="y", limits=(-0.349066, 0.349066)),
    NodeSpec("BTSegment_joint", "BPy_joint", (0.0, 0.0, 0.060)),
    NodeSpec("BTx_joint", "BTSegment_joint", axis="x", limits=(-0.610865, 0.471239)),
    NodeSpec("BTz_joint", "BTx_joint", axis="z", limits=(-0.628319, 0.628319)),
    NodeSpec("BTy_joint", "BTz_joint", axis="y", limits=(-0.349066, 0.349066)),
    NodeSpec("collarSegment_joint", "BTy_joint", (0.0, 0.0, 0.188)),
    # BLNsegment_joint (lower neck, 22 mm above the collar) only carries the C7/CLAV markers here.
    NodeSpec("BLNsegment_joint", "collarSegment_joint", (0.0, 0.0, 0.022)),
)

# Right arm from the collar (thorax) frame. RSCx is locked in the model (limits [0, 0]): it is
# encoded as a fixed node. RSCz/RSCy (+-20 deg in mmm.xml) are not in the motion files: they stay
# 0 unless the arm is built with include_clavicle=True.
RIGHT_ARM_NODES: tuple[NodeSpec, ...] = (
    NodeSpec("RSCsegment_joint", "collarSegment_joint", (0.087, 0.0, 0.0)),
    NodeSpec("RSCx_joint", "RSCsegment_joint"),  # locked, limits [0, 0] in the model
    NodeSpec("RSCz_joint", "RSCx_joint", axis="z", limits=(-0.349066, 0.349066)),
    NodeSpec("RSCy_joint", "RSCz_joint", axis="y", limits=(-0.349066, 0.349066)),
    NodeSpec("RSsegment_joint", "RSCy_joint", (0.023, 0.0, 0.0)),
    NodeSpec("RSx_joint", "RSsegment_joint", axis="x", limits=(-1.22173, 3.31613)),
    NodeSpec("RSz_joint", "RSx_joint", axis="z", limits=(-1.0472, 1.22173)),
    NodeSpec("RSy_joint", "RSz_joint", axis="y", limits=(-2.79253, 0.0)),
    NodeSpec("REsegment_joint", "RSy_joint", (0.0, 0.0, -0.188)),
    NodeSpec("REx_joint", "REsegment_joint", axis="x", limits=(0.0, 2.79253)),
    NodeSpec("REz_joint", "REx_joint", axis="z", limits=(-1.5708, 1.5708)),
    NodeSpec("RWsegment_joint", "REz_joint", (0.0, 0.0, -0.145)),
    NodeSpec("RWx_joint", "RWsegment_joint", axis="x", limits=(-0.523599, 0.349066)),
    NodeSpec("RWy_joint", "RWx_joint", axis="y", limits=(-1.5708, 1.22173)),
    NodeSpec("Hand R Root", "RWy_joint"),
    NodeSpec("Hand R Palm", "Hand R Root"),
    # "Hand R TCP": TCP_OFFSET + roll 180 deg, added by the builder.
)

#: Joint names (right side) in CHAIN order; the left side replaces the leading 'R' by 'L'.
ARM_JOINTS = ("RSx_joint", "RSz_joint", "RSy_joint", "REx_joint", "REz_joint", "RWx_joint", "RWy_joint")
TORSO_JOINTS = ("BPx_joint", "BPz_joint", "BPy_joint", "BTx_joint", "BTz_joint", "BTy_joint")
CLAVICLE_JOINTS = ("RSCz_joint", "RSCy_joint")


@dataclass(frozen=True)
class SegmentInertia:
    """Winter segment carried by an MMM node (right side): M = 1 kg, L = 1 m.

    ``mass`` is the fraction of body mass; ``com`` (m) and the diagonal ``inertia`` (kg m^2, about
    the CoM, node-frame axes) are expressed in the frame of ``node``. The mass of a limb segment
    sits on the node at its DISTAL end: the upper arm on ``REsegment_joint`` (the elbow) with its
    CoM 106 mm back up towards the shoulder, the forearm on ``RWsegment_joint``, the hand on
    ``Hand R Palm``.
    """

    segment: str
    node: str
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]


SEGMENT_INERTIAS: tuple[SegmentInertia, ...] = (
    SegmentInertia("pelvis", "BPSegment_joint", 0.11, (0.0, 0.0, -0.0358), (0.000213504, 0.000346519, 0.000329859)),
    SegmentInertia("abdomen", "BTSegment_joint", 0.10, (0.0, 0.0, -0.0336), (0.000107917, 0.000107917, 7.74494e-05)),
    SegmentInertia(
        "thorax", "collarSegment_joint", 0.17, (0.0, 0.0, -0.03384), (0.000662659, 0.000831018, 0.000469138)
    ),
    SegmentInertia("shoulder", "RSsegment_joint", 0.021, (-0.010, 0.0, 0.0), (4.07431e-06, 5.5073e-06, 5.18568e-06)),
    SegmentInertia("upper_arm", "REsegment_joint", 0.027, (0.0, 0.0, 0.106), (5.90063e-05, 5.90086e-05, 3.96211e-06)),
    SegmentInertia("forearm", "RWsegment_joint", 0.016, (0.0, 0.0, 0.0826), (2.35586e-05, 2.334e-05, 1.50684e-06)),
    SegmentInertia("hand", "Hand R Palm", 0.006, (0.0, 0.0, -0.0546), (5.188e-06, 3.90222e-06, 1.41993e-06)),
)


@dataclass(frozen=True)
class Marker:
    """A KIT marker-set marker fixed on an MMM node: offset (m, L = 1 m) in the node frame.

    ``name`` is the side-free C3D name for the arm markers ('HTS' -> 'RHTS'/'LHTS'), or the full
    name for centre-line markers (``side_free=False``). ``node`` is the right-side node name.
    """

    name: str
    node: str
    offset: tuple[float, float, float]
    side_free: bool = True
    #: left-side offset where the model file does not mirror the right one (None: mirror x)
    left_offset: tuple[float, float, float] | None = None


# Offsets transcribed from the <Sensor type='position' name='MARKER_...'> elements of mmm.xml
# (right side). HPS and IFD sit on finger nodes; with the fingers at 0 (they are not recorded)
# they are fixed in the palm frame: the finger-node transforms (RightFingerJoint50y_joint at
# (0, -12.88, -9.97) mm; RightFingerJoint21x_joint at (0, 13.554, -48.3) mm, then 26.46 + 15.444 mm
# along z), both rotated by [[0,1,0],[1,0,0],[0,0,-1]], compose to the palm-frame points below.
MARKERS: tuple[Marker, ...] = (
    Marker("SHO", "RSsegment_joint", (-0.0153, -0.00113565, 0.019954)),
    Marker("UPA", "REsegment_joint", (0.026233, 0.0026444, 0.12653)),
    Marker("AEL", "REsegment_joint", (0.030, 0.0, 0.0)),
    Marker("AOL", "REx_joint", (0.0, -0.030, 0.0)),
    Marker("WTS", "RWsegment_joint", (0.015, 0.0175, 0.003)),
    Marker("WPS", "RWsegment_joint", (0.015, -0.0175, 0.003)),
    Marker("FRA", "RWsegment_joint", (0.0154, 0.000930038, 0.0635425)),
    Marker("HTS", "Hand R Palm", (0.0093514, 0.012663, -0.046388)),
    Marker("HPS", "Hand R Palm", (0.008358, -0.021035, -0.039243)),
    Marker("IFD", "Hand R Palm", (0.0075, 0.013554, -0.098704)),
    # RBAK/LBAK are placed asymmetrically on purpose (the KIT marker set breaks the symmetry
    # so that left and right can be told apart): the left offset is given explicitly.
    Marker(
        "BAK", "RSCsegment_joint", (-0.044104, -0.067987, -0.077706), left_offset=(0.0402164, -0.051365, 0.00707746)
    ),
    Marker("STRN", "collarSegment_joint", (-0.000205368, 0.068433, -0.11598), side_free=False),
    Marker("T10", "collarSegment_joint", (0.0, -0.0625189, -0.111766), side_free=False),
    Marker("C7", "BLNsegment_joint", (0.0, -0.0389454, -0.000688374), side_free=False),
    Marker("CLAV", "BLNsegment_joint", (-0.000205368, 0.0518562, -0.031823), side_free=False),
    Marker("L3", "BPSegment_joint", (0.0, -0.050, 0.038222), side_free=False),
)


def side_prefix(side: str) -> str:
    """'R' for "right", 'L' for "left"."""
    return {"right": "R", "left": "L"}[side]
