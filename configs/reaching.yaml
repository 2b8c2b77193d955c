# reaching: transfer of take_book_from_shelf_right_arm_01 (right arm), one of the paper's five motions.
name: reaching
robot: {name: armar6, arm: right}
scene:
  motion: {file: kit/take_book_from_shelf_right_arm_01.xml, arm: right, tolerance: 0.15, distance: joint, method: riemannian}
variants:
  kinetic: {metric: kinetic}
  exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
  inv: {metric: barrier, barrier: inv, sigma: 1.0}
paper:
  joint_limit_violation_pct: {kinetic: 0, exp: 0, inv: 0}
  self_collision_pct: {kinetic: 0, exp: 0, inv: 0}
