"""Evaluation protocols side by side: held-out terrains, trajectories and patches."""
