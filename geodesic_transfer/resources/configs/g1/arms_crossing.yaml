# Arms crossing on the Unitree G1 (ARMAR-6's arms_crossing, paper Table I, scaled to the G1):
# one geodesic moves the right hand from beside the body across to the left side, over the left
# forearm, which is held in front of the torso. The pelvis frame (x forward, z up). Joint
# vectors (rad): the left arm with its forearm turned inwards (hand at (0.19, -0.01, 0.10) m);
# the right hand from (0.14, -0.29, 0.01) m to (0.22, 0.05, 0.22) m (IK), the upper arm raised
# forwards and abducted so that it clears the shoulder housing.
name: g1_arms_crossing
robot:
  name: g1
  arm: right
  other_arm: [-0.3, 0.25, -1.0, 0.0, 0.0, 0.0, 0.0]
scene:
  start: {joints: [0.3, -0.5, 0.0, 0.3, 0.0, 0.0, 0.0]}
  goal: {joints: [-1.314, -0.442, 1.428, -0.133, 0.071, 0.084, 0.229]}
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
