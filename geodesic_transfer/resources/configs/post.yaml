# Post (beyond the paper): the right hand goes from low right to high left of a vertical post
# (a capsule) that the straight joint-space line runs through, one geodesic. It shows that a
# compact-support barrier keeps the detour the restoration of the straight line chose (nothing
# acts beyond d0), and that `initial_guess` continues it from the inverse barrier's path
# instead (README, Limitations). Start and goal are hand positions (world frame), solved by IK.
name: post
robot: {name: armar6, arm: right}
scene:
  start: {hand: [0.6, -0.35, 0.9]}
  goal: {hand: [0.45, 0.1, 1.2]}
  duration: 1.5
  obstacles:
    - {type: capsule, a: [0.55, -0.1, 0.8], b: [0.55, -0.1, 1.3], radius: 0.04, name: post}
    - {type: sphere, center: [0.3, -0.5, 1.5], radius: 0.1, name: ball}
variants:
  kinetic: {metric: kinetic}
  inv: {metric: barrier, barrier: inv, sigma: 1.0}
  compact: {metric: barrier, barrier: compact, sigma: 1.0, d0: 0.2}
  compact_from_inv: {metric: barrier, barrier: compact, sigma: 1.0, d0: 0.2, initial_guess: inv}
