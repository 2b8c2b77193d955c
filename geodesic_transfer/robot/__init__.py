"""Robot models from URDF: exact float64 kinematics and the kinetic-energy metric M(q)."""

from geodesic_transfer.robot.chain import KinematicChain
from geodesic_transfer.robot.frames import JointFrames, LinkPoses
from geodesic_transfer.robot.model import RobotArm
from geodesic_transfer.robot.registry import ROBOTS, available_robots, load_robot
from geodesic_transfer.robot.urdf import UrdfModel, load_urdf, parse_urdf, sanitize_urdf_text

__all__ = [
    "ROBOTS",
    "JointFrames",
    "KinematicChain",
    "LinkPoses",
    "RobotArm",
    "UrdfModel",
    "available_robots",
    "load_robot",
    "load_urdf",
    "parse_urdf",
    "sanitize_urdf_text",
]
