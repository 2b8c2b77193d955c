"""Human motion input: MMM XML motions (KIT database) and C3D marker trajectories.

Conventions: seconds, metres, radians; root rotation ``R = Rz(c) Ry(b) Rx(a)`` from the three
MMM ``RootRotation`` angles ``(a, b, c)`` in file order (see :mod:`.types`).
"""

from geodesic_transfer.motion.c3d_markers import MarkerTrajectories, load_c3d_markers
from geodesic_transfer.motion.mmm_checks import MAX_REPAIR_FRACTION, MAX_REPAIR_RUN
from geodesic_transfer.motion.mmm_parse import MotionWarning
from geodesic_transfer.motion.mmm_writer import write_motion_legacy
from geodesic_transfer.motion.mmm_xml import list_motions, load_motion
from geodesic_transfer.motion.types import Motion, matrix_to_root_angles, root_angles_to_matrix

__all__ = [
    "Motion",
    "MotionWarning",
    "MarkerTrajectories",
    "MAX_REPAIR_FRACTION",
    "MAX_REPAIR_RUN",
    "list_motions",
    "load_motion",
    "load_c3d_markers",
    "write_motion_legacy",
    "root_angles_to_matrix",
    "matrix_to_root_angles",
]
