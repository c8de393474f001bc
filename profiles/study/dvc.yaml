# The classifier study, a kept profile: every lever x architecture x seed, chosen on val
# (conf/study/default.yaml, docs/results.md "The classifier study"). No stage of the default
# `dvc repro`; run it with
#   dvc repro profiles/study/dvc.yaml
# It writes data/study/ and reports/study/, committed and rendered by the docs.
stages:
  study:
    wdir: ../..
    # the classifier study (conf/study/): every lever x architecture x seed, chosen on val
    cmd: python -m quadtrav.study
    deps:
      - data/datasets
      - data/terrains
      - src/quadtrav/__init__.py
      - src/quadtrav/atomic.py
      - src/quadtrav/config.py
      - src/quadtrav/errors.py
      - src/quadtrav/figures.py
      - src/quadtrav/fingerprint.py
      - src/quadtrav/heightmap.py
      - src/quadtrav/npz.py
      - src/quadtrav/parallel.py
      - src/quadtrav/paths.py
      - src/quadtrav/tracking.py
      - src/quadtrav/dataset/__init__.py
      - src/quadtrav/dataset/config.py
      - src/quadtrav/dataset/patches.py
      - src/quadtrav/dataset/records.py
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/classifiers.py
      - src/quadtrav/evaluate/config.py
      - src/quadtrav/evaluate/figures.py
      - src/quadtrav/evaluate/geometric.py
      - src/quadtrav/evaluate/metrics.py
      - src/quadtrav/evaluate/stage.py
      - src/quadtrav/robot
      - src/quadtrav/rollouts/__init__.py
      - src/quadtrav/rollouts/config.py
      - src/quadtrav/rollouts/figure.py
      - src/quadtrav/rollouts/records.py
      - src/quadtrav/rollouts/stage.py
      - src/quadtrav/rollouts/trials.py
      - src/quadtrav/study
      - src/quadtrav/terrain/__init__.py
      - src/quadtrav/terrain/figure.py
      - src/quadtrav/train/__init__.py
      - src/quadtrav/train/callbacks.py
      - src/quadtrav/train/checkpoint.py
      - src/quadtrav/train/config.py
      - src/quadtrav/train/data.py
      - src/quadtrav/train/model.py
      - src/quadtrav/train/module.py
      - src/quadtrav/train/patches.py
      - src/quadtrav/train/stage.py
    params:
      - study
      - models
      - optimizers
      # the trainer settings a lever does not set (it sets seed, budget, mirror, target and
      # schedule itself, so adopting a lever as the default leaves the study up to date)
      - train.batch_size
      - train.val_set
      - train.max_epochs
      - train.num_workers
      - train.accelerator
      - train.deterministic
      - train.num_threads
      - train.progress_bar
    outs:
      - data/study:
          persist: true   # seeds already trained are kept: an interrupted study resumes
    metrics:
      - reports/study/study.json:
          cache: false
    plots:
      - reports/study/figures:
          cache: false
