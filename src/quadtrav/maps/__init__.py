"""Traversability maps: each heading's lattice, the dense and patch paths, the file format, the
``maps`` stage and its figure."""
