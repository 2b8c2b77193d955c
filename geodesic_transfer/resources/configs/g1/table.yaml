# Table on the Unitree G1 (ARMAR-6's table scene at the G1's size): the right hand starts below a
# small table in front of the robot and ends above it, one geodesic. Positions in the G1's world
# frame, its pelvis (x forward, y left, z up; the shoulders at z = 0.29 m, the arm 0.41 m long);
# the end points are hand positions solved by IK.
name: g1_table
robot: {name: g1, arm: right}
scene:
  start: {hand: [0.24, -0.17, -0.02]}
  goal: {hand: [0.26, -0.17, 0.20]}
  duration: 2.0
  obstacles:
    - {type: box, center: [0.27, -0.2, 0.06], size: [0.14, 0.36, 0.03]}
variants:
  kinetic: {metric: kinetic}
  exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
  # the paper's literal setting: sigma = 1, one inverse-barrier term per region pair, continued
  # from the M geodesic
  inv_paper: {metric: barrier, barrier: inv, sigma: 1.0, initial_guess: kinetic}
  # the default strict variant: the inverse barrier with compact support (exactly M beyond d0:
  # 0.2 rad from a joint limit, 0.05 m from a region), each term relative to M's effective
  # inertia along its direction (scale: kinetic, dimensionless sigma), continued from M's geodesics
  inv: {metric: barrier, barrier: compact, sigma: 0.1, d0: 0.2, scale: kinetic, self_collision: {d0: 0.05}, obstacles: {d0: 0.05}, initial_guess: kinetic}
  collision_ik: {metric: collision_ik}
