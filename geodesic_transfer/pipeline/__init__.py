"""The staged pipeline: scene or motion -> key configurations -> geodesics per variant ->
executed trajectories -> scores, plots and recordings."""
