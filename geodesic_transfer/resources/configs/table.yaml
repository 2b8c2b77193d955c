# Table (paper Table II, Fig. 7): the right hand starts below a table in front of ARMAR-6 and
# ends above it, one geodesic. Joint vectors: arm_t12 ... arm_t8 of the right arm (rad),
# found by IK for the hand at world (0.65, -0.30, 0.62) m and (0.62, -0.25, 1.02) m.
name: table
robot: {name: armar6, arm: right}
scene:
  start: {joints: [0.642, 0.286, -0.085, 0.157, 0.095, -0.617, 0.542, -1.295]}
  goal: {joints: [1.296, 1.529, -0.14, -0.353, 1.873, -0.12, 0.333, 0.836]}
  duration: 2.0
  obstacles:
    - {type: box, center: [0.7, -0.1, 0.8], size: [0.3, 0.8, 0.04]}
variants:
  kinetic: {metric: kinetic}
  exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
  # the paper's literal setting: sigma = 1, one inverse-barrier term per region pair
  # continued from the M geodesic (the barrier bends M's geodesic; from the straight line the solve
  # ended higher and twice as slowly over 20 initial perturbations: docs/performance.md, Local optima)
  inv_paper: {metric: barrier, barrier: inv, sigma: 1.0, initial_guess: kinetic}
  # the default strict variant: the inverse barrier with compact support (exactly M beyond d0:
  # 0.2 rad from a joint limit, 0.05 m from a region), each term relative to M's effective
  # inertia along its direction (scale: kinetic, dimensionless sigma), continued from M's geodesics
  inv: {metric: barrier, barrier: compact, sigma: 0.1, d0: 0.2, scale: kinetic, self_collision: {d0: 0.05}, obstacles: {d0: 0.05}, initial_guess: kinetic}
  # CollisionIK (Rakita et al.): groove losses on the hand position and orientation, joint
  # velocity, acceleration and jerk, hinge losses on the capsule distances; steps of at most
  # twice the velocity limits; the straight hand line runs through the table, so detours around
  # the table top (cleared by 0.15 m) are tried until one reaches the goal
  collision_ik: {metric: collision_ik, weights: {position: 1.0, orientation: 0.05, collision: 5.0, speed_limit: 2.0, detour_clearance: 0.15}}
paper:
  obstacle_collision_pct: {kinetic: 64, exp: 50, inv_paper: 0, collision_ik: 0}
  length_kinetic: {kinetic: 1.20, exp: 1.40, inv_paper: 3.01, collision_ik: 6.14}
