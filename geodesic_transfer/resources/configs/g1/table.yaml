# Table on the Unitree G1 (ARMAR-6's table scene, paper Table II, scaled to the G1): the right
# hand starts below a tabletop in front of the robot and ends above it, one geodesic. The
# pelvis frame (x forward, z up; the pelvis is about 0.79 m above the floor). ARMAR-6's
# table and hand positions relative to its right shoulder, scaled by the arm lengths
# (0.41 / 1.04 m): a 12 x 36.5 cm top whose right edge lies 7.5 cm beyond the hand, raised to
# z = 0.075-0.095 m (0.86 m above the floor) so that the G1's forearm passes under its front
# edge. Joint vectors: shoulder pitch/roll/yaw, elbow, wrist roll/pitch/yaw of the right arm
# (rad), found by IK for the hand at (0.25, -0.16, -0.01) m and (0.22, -0.14, 0.19) m.
name: g1_table
robot: {name: g1, arm: right}
scene:
  start: {joints: [-0.305, -0.18, 0.31, 0.992, 0.86, -0.295, 0.415]}
  goal: {joints: [-0.867, -1.294, 1.409, -0.398, 1.338, -0.296, 0.264]}
  duration: 2.0
  obstacles:
    - {type: box, center: [0.25, -0.0525, 0.085], size: [0.12, 0.365, 0.02]}
variants:
  kinetic: {metric: kinetic}
  exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
  # the paper's literal setting: sigma = 1, one inverse-barrier term per region pair, continued
  # from the M geodesic (as on ARMAR-6's table)
  inv_paper: {metric: barrier, barrier: inv, sigma: 1.0, initial_guess: kinetic}
  # the default strict variant: the inverse barrier with compact support (exactly M beyond d0:
  # 0.2 rad from a joint limit, 0.05 m from a region), each term relative to M's effective
  # inertia along its direction (scale: kinetic, dimensionless sigma), continued from M's geodesics
  inv: {metric: barrier, barrier: compact, sigma: 0.1, d0: 0.2, scale: kinetic, self_collision: {d0: 0.05}, obstacles: {d0: 0.05}, initial_guess: kinetic}
