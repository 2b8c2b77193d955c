# Unitree G1 (29 DoF, rev 1.0) from example-robot-data (the optional extra [robots]); upstream
# unitree_ros/robots/g1_description, BSD-3-Clause (robots/g1_description/README.md of the package).
# The URDF's root link is the pelvis (its floating base joint is dropped): obstacles of a G1
# config are in the pelvis frame (x forward, y left, z up; the pelvis stands about 0.79 m above
# the floor). The arms hang off torso_link, above the three waist joints, which are held at 0 with
# the legs.
name: g1
description: "Unitree G1 humanoid (extra [robots]: package 'example-robot-data'), 7-DoF arms, base 'torso_link'"
licence: "BSD-3-Clause (Unitree, via example-robot-data: robots/g1_description/README.md)"
urdf:
  package: example-robot-data
  file: robots/g1_description/urdf/g1_29dof_rev_1_0.urdf
  extra: robots
frozen_joints: {waist_yaw_joint: 0.0, waist_roll_joint: 0.0, waist_pitch_joint: 0.0}
# fitted by `geodesic-transfer fit-collision g1 --out g1_collision.json` with the shape rules of
# `fit`: a static link is a single box where that is <= 0.9 x the capsule's volume, else as for
# any robot; the torso a union of up to 12 boxes, each split lowering the volume by >= 1 % (one
# box around it covers the space in front of the shoulder housings, up to 3 cm beyond the mesh,
# where the upper arm passes when the arms cross)
collision: g1_collision.json
fit: {box_factor: 0.9, links: {torso_link: {max_boxes: 12, split_gain: 0.99}}}
# the rubber hands have no collision geometry in the file: their visual meshes are fitted
collision_from_visual: [left_rubber_hand, right_rubber_hand]
# neither the URDF nor Unitree's documents give joint accelerations: as for ARMAR-6, each joint
# may reach its URDF velocity limit from rest in 0.5 s (a modelling choice; torques bound it too)
time_to_full_speed: 0.5
arms:
  right:
    base_link: torso_link
    end_link: right_rubber_hand
    # the roll link's origin lies within 7 mm of the point where the three shoulder axes meet
    shoulder_link: right_shoulder_roll_link
    # at 0 the upper arm hangs and the forearm points forward (elbow at 90 deg): hand x is
    # distal (MMM TCP z) and hand y is -x of the MMM TCP on both arms, the palms facing the
    # body (inferred from the kinematic files; used only with orientation targets)
    hand_alignment: [[0, -1, 0], [0, 0, -1], [1, 0, 0]]
    # held (while the left arm moves): the rest pose with the upper arm abducted by 0.25 rad, so
    # that it clears the torso (at 0 it hangs within millimetres of the torso's mesh)
    held: [0.0, -0.25, 0.0, 0.0, 0.0, 0.0, 0.0]
  left:
    base_link: torso_link
    end_link: left_rubber_hand
    shoulder_link: left_shoulder_roll_link
    hand_alignment: [[0, -1, 0], [0, 0, -1], [1, 0, 0]]
    held: [0.0, 0.25, 0.0, 0.0, 0.0, 0.0, 0.0]
