"""The experiment workflow: one model trained and scored under a short, fixed budget, for
``dvc exp`` grids (the ``experiment`` stage) and Hydra sweeps (``python -m quadtrav.train
-m ...``). See :mod:`quadtrav.experiment.run`."""
