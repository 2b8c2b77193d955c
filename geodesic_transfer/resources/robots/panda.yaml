# Franka Emika Panda from example-robot-data (the optional extra [robots]).
name: panda
description: "Franka Emika Panda (extra [robots]: package 'example-robot-data'), 7-DoF, fingers frozen"
licence: "Apache-2.0 (example-robot-data, robots/panda_description/LICENSE)"
urdf:
  package: example-robot-data
  file: panda_description/urdf/panda.urdf
  extra: robots
arms:
  arm:
    base_link: panda_link0
    end_link: panda_hand
    shoulder_link: panda_link1
