"""Evaluation: classifiers on held-out terrains, traversability maps and their figures."""
