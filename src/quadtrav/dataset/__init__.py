"""Labeled heightmap patches from the rollouts (the ``dataset`` stage)."""
