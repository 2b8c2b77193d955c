# waving_long: transfer of Trial_75 (right arm), stands in for the paper's waving_neutral04 (not available).
name: waving_long
robot: {name: armar6, arm: right}
scene:
  motion: {file: kit/Trial_75.xml, arm: right, tolerance: 0.15, distance: joint, method: riemannian}
variants:
  kinetic: {metric: kinetic}
  exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
  inv: {metric: barrier, barrier: inv, sigma: 1.0}
paper:
  joint_limit_violation_pct: {kinetic: 46.8, exp: 47.6, inv: 0}
  self_collision_pct: {kinetic: 0, exp: 0, inv: 0}
