# Defaults of `geodesic-transfer transfer MOTION.xml`: the motion, arm and tolerance come
# from the command line; everything else from here (copy and pass --config to change).
name: ""
robot: {name: armar6, arm: right}
scene:
  motion: {file: "", tolerance: 0.15, distance: joint, method: riemannian}
variants:
  kinetic: {metric: kinetic}
  exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
  inv: {metric: barrier, barrier: inv, sigma: 1.0}
