# Arms crossing with both arms moving: one 16-joint geodesic takes the right hand from beside
# the body across to the left side (as in arms_crossing) while the left hand comes in from beside
# the body to the front of the torso, under the right forearm. The straight line between the two
# postures runs the right hand through the left wrist for half of its length.
# Joint vectors (rad), the right arm's 8 then the left arm's, found by IK: right hand from world
# (0.35, -0.45, 0.85) m to (0.45, 0.25, 1.15) m; left hand from (0.35, 0.45, 0.85) m to
# (0.45, -0.05, 0.95) m.
name: arms_crossing_both
robot:
  name: armar6
  arm: both
scene:
  start: {joints: [1.296, 0.767, 0.619, 0.204, 1.756, 0.024, -0.211, 0.604,
                   -0.077, 0.416, 0.038, 0.113, 1.196, -2.765, -0.248, -1.5]}
  goal: {joints: [0.856, 1.573, 0.67, 1.06, 1.956, 0.051, -0.52, 0.099,
                  -0.2, -0.023, -0.132, 0.695, 1.728, 0.048, -0.257, 0.083]}
  duration: 2.0
variants:
  kinetic: {metric: kinetic}
  # the default strict variant (see arms_crossing.yaml), continued from M's geodesic
  inv: {metric: barrier, barrier: compact, sigma: 0.1, d0: 0.2, scale: kinetic, self_collision: {d0: 0.05}, obstacles: {d0: 0.05}, initial_guess: kinetic}
