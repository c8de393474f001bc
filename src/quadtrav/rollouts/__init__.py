"""Rollout labeling: the simulated quadruped walks every terrain (the ``rollouts`` stage)."""
