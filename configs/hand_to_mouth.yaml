# hand_to_mouth: transfer of hand_to_mouth_right_arm_01 (right arm), stands in for the paper's throwing and pointing (not available).
name: hand_to_mouth
robot: {name: armar6, arm: right}
scene:
  motion: {file: kit/hand_to_mouth_right_arm_01.xml, arm: right, tolerance: 0.15, distance: joint, method: riemannian}
variants:
  kinetic: {metric: kinetic}
  exp: {metric: barrier, barrier: exp, sigma: 1.0, lam: 0.05}
  inv: {metric: barrier, barrier: inv, sigma: 1.0}
