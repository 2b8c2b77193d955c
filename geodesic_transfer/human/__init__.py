"""The human side: the MMM reference model's arm (scaled by the subject) and marker checks.

:func:`mmm_arm` builds a :class:`HumanArm` (a :class:`~geodesic_transfer.robot.RobotArm`) from the
published MMM/Winter tables in :mod:`.mmm_tables`; :func:`world_arm_points` places it in the world
for a recorded motion; :func:`validate_against_markers` compares model markers with C3D markers.
"""

from geodesic_transfer.human.markers import model_marker_positions, validate_against_markers
from geodesic_transfer.human.mmm_arm import (
    MIRROR_SIGNS,
    ROOT_LINK,
    HumanArm,
    link_name,
    mmm_arm,
    mmm_upper_body_urdf,
    urdf_to_string,
    world_arm_points,
)

__all__ = [
    "MIRROR_SIGNS",
    "ROOT_LINK",
    "HumanArm",
    "link_name",
    "mmm_arm",
    "mmm_upper_body_urdf",
    "model_marker_positions",
    "urdf_to_string",
    "validate_against_markers",
    "world_arm_points",
]
