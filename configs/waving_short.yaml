# waving_short: transfer of wave_left01 (left arm), one of the paper's five motions.
name: waving_short
robot: {name: armar6, arm: left}
scene:
  motion: {file: kit/wave_left01.xml, arm: left, tolerance: 0.15, distance: joint, method: riemannian}
variants:
  kinetic: {metric: kinetic}
  exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
  inv: {metric: barrier, barrier: inv, sigma: 1.0}
paper:
  joint_limit_violation_pct: {kinetic: 99.1, exp: 99.1, inv: 0}
  self_collision_pct: {kinetic: 24.7, exp: 19.9, inv: 0}
