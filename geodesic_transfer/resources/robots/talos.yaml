# PAL Robotics TALOS (reduced model) from example-robot-data (the optional extra [robots]);
# upstream pal-robotics/talos_robot, Apache-2.0 (robots/talos_data/README.md of the package).
# The arms hang off torso_2_link; torso, head, legs and grippers are held at 0.
name: talos
description: "PAL Robotics TALOS (extra [robots]: package 'example-robot-data'), 7-DoF arms, base 'torso_2_link'"
licence: "Apache-2.0 (PAL Robotics, via example-robot-data: robots/talos_data/README.md)"
urdf:
  package: example-robot-data
  file: robots/talos_data/robots/talos_reduced.urdf
  extra: robots
# fitted by `geodesic-transfer fit-collision talos --out talos_collision.json --mesh-margin -1`
# (the mesh stages skipped: the pair sets rest on the capsule model alone)
collision: talos_collision.json
# the URDF gives no joint accelerations: each joint may reach its velocity limit in 0.5 s
time_to_full_speed: 0.5
arms:
  right:
    base_link: torso_2_link
    end_link: gripper_right_base_link
    shoulder_link: arm_right_2_link
  left:
    base_link: torso_2_link
    end_link: gripper_left_base_link
    shoulder_link: arm_left_2_link
