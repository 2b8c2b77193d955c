"""Fit the collision model of a robot (default ARMAR-6) and write the package's
``<robot>_collision.json`` (geodesic_transfer/resources/data/): the same as
``geodesic-transfer fit-collision ROBOT --out FILE`` with the shipped file as FILE."""

import sys

from geodesic_transfer.cli import main
from geodesic_transfer.collision.robot_geometry import default_model_path

args = sys.argv[1:]
robot = args[0] if args and not args[0].startswith("-") else "armar6"
rest = args[1:] if args and not args[0].startswith("-") else args
if "--out" not in rest:
    rest = [*rest, "--out", str(default_model_path(robot)), "--overwrite"]
sys.exit(main(["fit-collision", robot, *rest]))
