"""Baselines the geodesic transfer is compared against."""
