# The quadtrav pipeline. `dvc repro` runs it from the committed params.yaml;
# `dvc exp run -S key=value` recomposes conf/ (Hydra) into params.yaml first.
# Stages: terrain -> rollouts -> dataset -> train@<model> -> evaluate -> navigate.
stages:
  terrain:
    cmd: python -m quadtrav.terrain
    deps:
      - src/quadtrav/terrain
      - src/quadtrav/heightmap.py
    params:
      - terrain
    outs:
      - data/terrains
    metrics:
      - reports/terrain.json:
          cache: false
    plots:
      - reports/terrain:
          cache: false
