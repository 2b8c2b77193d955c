"""Timing suites; each prints JSON. Medians of repeated runs, wall time on this machine."""
