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
  rollouts:
    cmd: python -m quadtrav.rollouts
    deps:
      - data/terrains
      - src/quadtrav/robot
      - src/quadtrav/rollouts/config.py
      - src/quadtrav/rollouts/figure.py
      - src/quadtrav/rollouts/records.py
      - src/quadtrav/rollouts/stage.py
      - src/quadtrav/rollouts/trials.py
    params:
      - robot
      - rollouts
    outs:
      - data/rollouts:
          persist: true   # kept while the stage runs, so an interrupted run resumes
    metrics:
      - reports/rollouts.json:
          cache: false
    plots:
      - reports/rollouts:
          cache: false
  dataset:
    cmd: python -m quadtrav.dataset
    deps:
      - data/terrains
      - data/rollouts
      - src/quadtrav/dataset
    params:
      - dataset
      - robot           # the flat-ground calibration walks the same robot
      - rollouts.speed_mps
      - rollouts.yaw_rate
      - rollouts.record_hz
      - rollouts.end
    outs:
      - data/datasets
    metrics:
      - reports/dataset.json:
          cache: false
    plots:
      - reports/dataset/examples.png:
          cache: false
  train:
    foreach: [baseline, improved]
    do:
      cmd: python -m quadtrav.train --model ${item}
      deps:
        - data/datasets
        - src/quadtrav/train
      params:
        - models.${item}
        - train
      outs:
        - data/models/${item}
      metrics:
        - reports/train/${item}.json:
            cache: false
      plots:
        - reports/train/${item}_curves.csv:
            cache: false
            x: epoch
            y: val_acc
