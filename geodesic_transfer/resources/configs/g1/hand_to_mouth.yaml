# hand_to_mouth on the Unitree G1: transfer of hand_to_mouth_right_arm_01 (right arm) (ARMAR-6's config of the same name, retargeted to the G1's arm); it stands in for the paper's throwing and pointing (not available).
name: g1_hand_to_mouth
robot: {name: g1, arm: right}
scene:
  motion: {file: kit/hand_to_mouth_right_arm_01.xml, arm: right, tolerance: 0.15, distance: joint, method: riemannian}
variants:
  kinetic: {metric: kinetic}
  exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
  # the paper's literal setting: sigma = 1, one inverse-barrier term per region pair
  inv_paper: {metric: barrier, barrier: inv, sigma: 1.0}
  # the default strict variant: the inverse barrier with compact support (exactly M beyond d0:
  # 0.2 rad from a joint limit, 0.05 m from a region), each term relative to M's effective
  # inertia along its direction (scale: kinetic, dimensionless sigma), continued from M's geodesics
  inv: {metric: barrier, barrier: compact, sigma: 0.1, d0: 0.2, scale: kinetic, self_collision: {d0: 0.05}, obstacles: {d0: 0.05}, initial_guess: kinetic}
