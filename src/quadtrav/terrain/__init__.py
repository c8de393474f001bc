"""Terrain generation (the ``terrain`` stage) and import of foreign heightmaps."""
