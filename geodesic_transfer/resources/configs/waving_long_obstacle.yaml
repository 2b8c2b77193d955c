# Waving long with an obstacle (paper Table II, Fig. 8): the waving_long transfer (Trial_75,
# right arm) with a sphere placed on the M-only hand path in the upper waving area
# (world frame). Key configurations that touch it are moved out before solving.
name: waving_long_obstacle
robot: {name: armar6, arm: right}
scene:
  motion: {file: kit/Trial_75.xml, arm: right, tolerance: 0.15, distance: joint, method: riemannian}
  obstacles:
    - {type: sphere, center: [0.02, -0.682, 1.81], radius: 0.08, name: ball}
variants:
  kinetic: {metric: kinetic}
  exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
  # the paper's literal setting: sigma = 1, one inverse-barrier term per region pair
  inv_paper: {metric: barrier, barrier: inv, sigma: 1.0}
  # the default strict variant: the inverse barrier with compact support (exactly M beyond d0:
  # 0.2 rad from a joint limit, 0.05 m from a region), each term relative to M's effective
  # inertia along its direction (scale: kinetic, dimensionless sigma), continued from M's geodesics
  inv: {metric: barrier, barrier: compact, sigma: 0.1, d0: 0.2, scale: kinetic, self_collision: {d0: 0.05}, obstacles: {d0: 0.05}, initial_guess: kinetic}
  # CollisionIK tracks the scaled human hand path (the waving asks for many times the velocity
  # limits: its steps are bounded by the default speed_limit, 20 x them)
  collision_ik: {metric: collision_ik}
paper:
  obstacle_collision_pct: {kinetic: 35.2, exp: 37.8, inv_paper: 0, collision_ik: 0}
  length_kinetic: {kinetic: 12.54, exp: 13.47, inv_paper: 21.35, collision_ik: null}
