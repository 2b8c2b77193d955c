# Arms crossing on the Unitree G1 (ARMAR-6's scene at the G1's size): one geodesic moves the right
# hand from beside the body across to the left side, over the left forearm, which is held in
# front of the torso. Joint vectors (rad) found by IK: left hand at world (pelvis frame)
# (0.24, 0.02, 0.13) m; right hand from (0.12, -0.26, 0.02) m to (0.24, 0.16, 0.30) m.
name: g1_arms_crossing
robot:
  name: g1
  arm: right
  other_arm: [-0.189, -0.13, -0.191, 0.025, -1.556, 0.604, 0.238]
scene:
  start: {joints: [0.033, -0.02, -0.142, 0.452, 1.784, -1.413, 0.289]}
  goal: {joints: [-1.084, 0.81, -0.207, 0.676, 1.698, 0.413, -0.036]}
  duration: 2.0
variants:
  kinetic: {metric: kinetic}
  exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
  # the paper's literal setting: sigma = 1, one inverse-barrier term per region pair
  inv_paper: {metric: barrier, barrier: inv, sigma: 1.0}
  # the default strict variant: the inverse barrier with compact support (exactly M beyond d0:
  # 0.2 rad from a joint limit, 0.05 m from a region), each term relative to M's effective
  # inertia along its direction (scale: kinetic, dimensionless sigma), continued from M's geodesics
  inv: {metric: barrier, barrier: compact, sigma: 0.1, d0: 0.2, scale: kinetic, self_collision: {d0: 0.05}, obstacles: {d0: 0.05}, initial_guess: kinetic}
