# Arms crossing (paper Table I, Fig. 7): one geodesic moves the right hand from beside the
# body across to the left side, over the left forearm, which is held in front of the torso.
# Joint vectors (rad) found by IK: left hand at world (0.45, -0.05, 0.95) m; right hand from
# (0.35, -0.45, 0.85) m to (0.45, 0.25, 1.15) m.
name: arms_crossing
robot:
  name: armar6
  arm: right
  other_arm: [-0.2, -0.023, -0.132, 0.695, 1.728, 0.048, -0.257, 0.083]
scene:
  start: {joints: [1.296, 0.767, 0.619, 0.204, 1.756, 0.024, -0.211, 0.604]}
  goal: {joints: [0.856, 1.573, 0.67, 1.06, 1.956, 0.051, -0.52, 0.099]}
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
paper:
  joint_limit_violation_pct: {kinetic: 100, exp: 100, inv_paper: 0}
  self_collision_pct: {kinetic: 54, exp: 65, inv_paper: 0}
