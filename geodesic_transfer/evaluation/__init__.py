"""Evaluation: scores of executed trajectories (paper Tables I and II) and plots."""
