# Embedded default of the main job: one ARMAR-6 right-arm geodesic around a sphere obstacle,
# solved under three metrics (M only, M + exponential barriers, M + inverse barriers).
# Joint vectors are in the order of load_robot("armar6", "right").joint_names, in rad.
robot: armar6
arm: right
start: [0.2, 0.0, 0.3, 0.0, 1.2, 0.0, 0.0, 0.0]
goal: [-0.6, 0.4, 1.4, 0.3, 1.6, -0.2, 0.2, 0.1]
obstacle:            # a sphere in the torso (base) frame, m
  center: [0.55, -0.35, -0.35]
  radius: 0.10
hand_radius: 0.08    # sphere around the hand link origin, m
variants:
  kinetic: {}
  exp: {sigma: 1.0, lam: 0.05}
  inv: {sigma: 1.0}
solver:
  num_control_points: 6
  num_samples: 32
