# Defaults of `geodesic-transfer transfer MOTION.xml`: the motion, arm and tolerance come
# from the command line; everything else from here (copy and pass --config to change).
name: ""
robot: {name: armar6, arm: right}
scene:
  motion: {file: "", tolerance: 0.15, distance: joint, method: riemannian}
variants:
  kinetic: {metric: kinetic}
  exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
  # the default strict variant: the inverse barrier with compact support (exactly M beyond d0),
  # relative to M's effective inertia along each region's direction, continued from M
  inv: {metric: barrier, barrier: compact, sigma: 0.1, d0: 0.2, scale: kinetic, self_collision: {d0: 0.05}, obstacles: {d0: 0.05}, initial_guess: kinetic}
