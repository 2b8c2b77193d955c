# KIT ARMAR-6. The URDF comes from the PyPI package 'armar' (CC BY-NC 4.0; never copied into
# this repository). Its file has a stray comma in the rpy of arm_t34_joint_r0/r1, repaired when
# it is read. *_r1 is the RIGHT arm, *_r0 the LEFT (r1 is r0 rotated 180 deg about the torso z
# axis, not mirrored).
name: armar6
description: "KIT ARMAR-6 humanoid (package 'armar'), 8-DoF arms, base 'torso'"
licence: "CC BY-NC 4.0 (package 'armar')"
urdf:
  package: armar
  file: armar/description/urdf/armar6.urdf
  install: "pip install armar==1.1.0"
# the prismatic torso joint: robot.torso_height (m) sets it, the pair sampling spans its range
torso: {joint: torso_joint, range: [-0.365, 0.0]}
collision: armar6_collision.json
arms:
  right:
    base_link: torso
    end_link: hand_fixed_r1
    # the shoulder is joint t23 (t12 is the clavicle-like joint the MMM arm has no counterpart of)
    shoulder_link: arm_t23_r1
    # t23, t45, t67 are continuous in the file; the real joints rotate endlessly, so one
    # revolution [-pi, pi] is the widest single chart of each (beyond it two values mean one pose)
    limits:
      arm_t23_joint_r1: [-pi, pi]
      arm_t45_joint_r1: [-pi, pi]
      arm_t67_joint_r1: [-pi, pi]
  left:
    base_link: torso
    end_link: hand_fixed_r0
    shoulder_link: arm_t23_r0
    limits:
      arm_t23_joint_r0: [-pi, pi]
      arm_t45_joint_r0: [-pi, pi]
      arm_t67_joint_r0: [-pi, pi]
    # the left hand frame is the right one rotated by pi about z (r0 is r1 rotated, not mirrored)
    hand_alignment: [[-1, 0, 0], [0, -1, 0], [0, 0, 1]]
