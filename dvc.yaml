# The quadtrav pipeline. `dvc repro` runs it from the committed params.yaml;
# `dvc exp run -S key=value` recomposes conf/ (Hydra) into params.yaml first.
# Stages: terrain -> rollouts -> dataset -> train@<model> -> evaluate -> navigate; the
# `experiment` stage trains the top-level model/optimizer for `dvc exp` grids.
stages:
  terrain:
    cmd: python -m quadtrav.terrain
    deps:
      - src/quadtrav/__init__.py
      - src/quadtrav/atomic.py
      - src/quadtrav/config.py
      - src/quadtrav/errors.py
      - src/quadtrav/figures.py
      - src/quadtrav/heightmap.py
      - src/quadtrav/npz.py
      - src/quadtrav/paths.py
      - src/quadtrav/tracking.py
      - src/quadtrav/terrain/__init__.py
      - src/quadtrav/terrain/__main__.py
      - src/quadtrav/terrain/families.py
      - src/quadtrav/terrain/figure.py
      - src/quadtrav/terrain/generate.py
      - src/quadtrav/terrain/metrics.py
      - src/quadtrav/terrain/stage.py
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
      - src/quadtrav/robot
      - src/quadtrav/rollouts/__init__.py
      - src/quadtrav/rollouts/__main__.py
      - src/quadtrav/rollouts/config.py
      - src/quadtrav/rollouts/figure.py
      - src/quadtrav/rollouts/records.py
      - src/quadtrav/rollouts/stage.py
      - src/quadtrav/rollouts/trials.py
      - src/quadtrav/terrain/__init__.py
      - src/quadtrav/terrain/figure.py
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
      - src/quadtrav/dataset
      - src/quadtrav/robot
      - src/quadtrav/rollouts/__init__.py
      - src/quadtrav/rollouts/config.py
      - src/quadtrav/rollouts/figure.py
      - src/quadtrav/rollouts/records.py
      - src/quadtrav/rollouts/stage.py
      - src/quadtrav/rollouts/trials.py
      - src/quadtrav/terrain/__init__.py
      - src/quadtrav/terrain/figure.py
    params:
      - dataset
      - robot           # the flat-ground calibration walks the same robot
      - rollouts.speed_mps
      - rollouts.yaw_rate
      - rollouts.record_hz
      - rollouts.end
      - evaluate.test_set   # the held-out set, refused in dataset.rules.sets
    outs:
      - data/datasets
    metrics:
      - reports/dataset.json:
          cache: false
    plots:
      - reports/dataset/examples.png:
          cache: false
      - reports/dataset/repeatability.png:
          cache: false
      - reports/dataset/label_rules.png:
          cache: false
  train:
    foreach: [baseline, improved]
    do:
      cmd: python -m quadtrav.train.stage --model ${item}  # not quadtrav.train: its Hydra app is another closure
      deps:
        - data/datasets
        - src/quadtrav/__init__.py
        - src/quadtrav/atomic.py
        - src/quadtrav/config.py
        - src/quadtrav/errors.py
        - src/quadtrav/fingerprint.py
        - src/quadtrav/npz.py
        - src/quadtrav/paths.py
        - src/quadtrav/tracking.py
        - src/quadtrav/dataset/__init__.py
        - src/quadtrav/dataset/records.py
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
  experiment:   # the experiment workflow: dvc exp run -S model=... -S optimizer=...
    cmd: python -m quadtrav.experiment
    deps:
      - data/ablation   # a cell's seed trained from the same config is reused, not retrained
      - data/datasets
      - src/quadtrav/__init__.py
      - src/quadtrav/atomic.py
      - src/quadtrav/config.py
      - src/quadtrav/errors.py
      - src/quadtrav/figures.py
      - src/quadtrav/fingerprint.py
      - src/quadtrav/npz.py
      - src/quadtrav/parallel.py
      - src/quadtrav/paths.py
      - src/quadtrav/tracking.py
      - src/quadtrav/ablation/__init__.py
      - src/quadtrav/ablation/config.py
      - src/quadtrav/ablation/stage.py
      - src/quadtrav/dataset/__init__.py
      - src/quadtrav/dataset/config.py
      - src/quadtrav/dataset/records.py
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/classifiers.py
      - src/quadtrav/evaluate/config.py
      - src/quadtrav/evaluate/figures.py
      - src/quadtrav/evaluate/geometric.py
      - src/quadtrav/evaluate/metrics.py
      - src/quadtrav/evaluate/scores.py
      - src/quadtrav/evaluate/stage.py
      - src/quadtrav/experiment/__init__.py
      - src/quadtrav/experiment/__main__.py
      - src/quadtrav/experiment/config.py
      - src/quadtrav/experiment/run.py
      - src/quadtrav/experiment/stage.py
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
      - model
      - optimizer
      - experiment
      - train
      - evaluate.threshold
    outs:
      - data/experiment
    metrics:
      - reports/experiment.json:
          cache: false
    plots:
      - reports/experiment_curves.csv:
          cache: false
  ablation:
    # every cell of ablation.cells (architecture x data, 2 x 2, and the optimizer swapped),
    # every seed of ablation.seeds, all under the grid's common budget, side by side
    cmd: python -m quadtrav.ablation
    deps:
      - data/datasets
      - src/quadtrav/__init__.py
      - src/quadtrav/atomic.py
      - src/quadtrav/config.py
      - src/quadtrav/errors.py
      - src/quadtrav/figures.py
      - src/quadtrav/fingerprint.py
      - src/quadtrav/npz.py
      - src/quadtrav/parallel.py
      - src/quadtrav/paths.py
      - src/quadtrav/tracking.py
      - src/quadtrav/ablation
      - src/quadtrav/dataset/__init__.py
      - src/quadtrav/dataset/config.py
      - src/quadtrav/dataset/records.py
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/classifiers.py
      - src/quadtrav/evaluate/config.py
      - src/quadtrav/evaluate/figures.py
      - src/quadtrav/evaluate/geometric.py
      - src/quadtrav/evaluate/metrics.py
      - src/quadtrav/evaluate/scores.py
      - src/quadtrav/evaluate/stage.py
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
      - ablation.seeds
      - ablation.max_samples
      - ablation.epoch_samples
      - ablation.patience
      - ablation.cells
      - models
      - optimizers
      - train
      - evaluate.test_set   # each seed scored on it where it trained, kept for compare
    outs:
      - data/ablation:
          persist: true   # seeds already trained are kept: an interrupted stage resumes
    metrics:
      - reports/ablation:
          cache: false
  protocols:
    # the paper's two setups under four evaluation protocols (held-out terrains, held-out
    # trajectories, a random patch split, the patch split with test as validation), every
    # run trained to its own validation plateau by one budget rule, with a memorizer and
    # the leakage of each split beside them (conf/protocols/default.yaml)
    cmd: python -m quadtrav.protocols
    deps:
      - data/datasets
      - data/models     # the held-out-terrain rows are the train stage's runs (held_out_runs)
      - reports/train
      - src/quadtrav/__init__.py
      - src/quadtrav/atomic.py
      - src/quadtrav/config.py
      - src/quadtrav/errors.py
      - src/quadtrav/figures.py
      - src/quadtrav/fingerprint.py
      - src/quadtrav/npz.py
      - src/quadtrav/parallel.py
      - src/quadtrav/paths.py
      - src/quadtrav/tracking.py
      - src/quadtrav/ablation/__init__.py
      - src/quadtrav/ablation/config.py
      - src/quadtrav/ablation/stage.py
      - src/quadtrav/dataset/__init__.py
      - src/quadtrav/dataset/config.py
      - src/quadtrav/dataset/records.py
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/classifiers.py
      - src/quadtrav/evaluate/config.py
      - src/quadtrav/evaluate/figures.py
      - src/quadtrav/evaluate/geometric.py
      - src/quadtrav/evaluate/metrics.py
      - src/quadtrav/evaluate/scores.py
      - src/quadtrav/evaluate/stage.py
      - src/quadtrav/protocols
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
      - protocols
      - ablation.cells    # a setup names a cell: its model, training set and optimizer
      - models
      - optimizers
      - train
      - evaluate.test_set
      - evaluate.threshold
      - evaluate.paper
    outs:
      - data/protocols:
          persist: true   # runs already trained are kept: an interrupted stage resumes
      - reports/protocols/curves.csv:
          cache: false
    metrics:
      - reports/protocols.json:
          cache: false
    plots:
      - reports/protocols.png:
          cache: false
      - reports/protocols/curves.png:
          cache: false
      - reports/protocols/leakage.png:
          cache: false
  evaluate:
    cmd: python -m quadtrav.evaluate
    deps:
      - data/datasets
      - data/models
      - src/quadtrav/__init__.py
      - src/quadtrav/atomic.py
      - src/quadtrav/config.py
      - src/quadtrav/errors.py
      - src/quadtrav/figures.py
      - src/quadtrav/fingerprint.py
      - src/quadtrav/npz.py
      - src/quadtrav/paths.py
      - src/quadtrav/tracking.py
      - src/quadtrav/dataset/__init__.py
      - src/quadtrav/dataset/config.py
      - src/quadtrav/dataset/records.py
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/__main__.py
      - src/quadtrav/evaluate/classifiers.py
      - src/quadtrav/evaluate/config.py
      - src/quadtrav/evaluate/figures.py
      - src/quadtrav/evaluate/geometric.py
      - src/quadtrav/evaluate/metrics.py
      - src/quadtrav/evaluate/stage.py
      - src/quadtrav/train/__init__.py
      - src/quadtrav/train/checkpoint.py
      - src/quadtrav/train/config.py
      - src/quadtrav/train/model.py
    params:
      - evaluate.test_set
      - evaluate.models
      - evaluate.threshold
      - evaluate.geometric
      - evaluate.bootstrap
      - dataset.patch
    outs:
      - data/evaluation/geometric.json
      - data/evaluation/predictions.npz
      - reports/per_terrain:
          cache: false
    metrics:
      - reports/metrics:
          cache: false
    plots:
      - data/evaluation/confusion:
          template: confusion
          x: predicted
          y: actual
      - reports/evaluation:
          cache: false
  calibrate:
    cmd: python -m quadtrav.evaluate.calibrate
    deps:
      - data/datasets
      - data/models
      - data/evaluation/geometric.json
      - data/evaluation/predictions.npz
      - src/quadtrav/__init__.py
      - src/quadtrav/atomic.py
      - src/quadtrav/config.py
      - src/quadtrav/errors.py
      - src/quadtrav/figures.py
      - src/quadtrav/fingerprint.py
      - src/quadtrav/npz.py
      - src/quadtrav/paths.py
      - src/quadtrav/tracking.py
      - src/quadtrav/dataset/__init__.py
      - src/quadtrav/dataset/config.py
      - src/quadtrav/dataset/records.py
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/calibrate.py
      - src/quadtrav/evaluate/calibration.py
      - src/quadtrav/evaluate/classifiers.py
      - src/quadtrav/evaluate/config.py
      - src/quadtrav/evaluate/figures.py
      - src/quadtrav/evaluate/geometric.py
      - src/quadtrav/evaluate/metrics.py
      - src/quadtrav/evaluate/stage.py
      - src/quadtrav/train/__init__.py
      - src/quadtrav/train/checkpoint.py
      - src/quadtrav/train/config.py
      - src/quadtrav/train/model.py
    params:
      - calibration
      - evaluate.test_set
      - evaluate.models
      - dataset.patch
    outs:
      - data/calibration
    metrics:
      - reports/calibration.json:
          cache: false
    plots:
      - reports/calibration:
          cache: false
  maps:
    cmd: python -m quadtrav.maps
    deps:
      - data/terrains
      - data/datasets
      - data/models
      - data/evaluation/geometric.json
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
      - src/quadtrav/dataset/labels.py
      - src/quadtrav/dataset/patches.py
      - src/quadtrav/dataset/records.py
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/classifiers.py
      - src/quadtrav/evaluate/config.py
      - src/quadtrav/evaluate/figures.py
      - src/quadtrav/evaluate/geometric.py
      - src/quadtrav/evaluate/metrics.py
      - src/quadtrav/evaluate/stage.py
      - src/quadtrav/maps
      - src/quadtrav/rollouts/__init__.py
      - src/quadtrav/rollouts/records.py
      - src/quadtrav/train/__init__.py
      - src/quadtrav/train/checkpoint.py
      - src/quadtrav/train/config.py
      - src/quadtrav/train/model.py
    params:
      - evaluate.test_set
      - evaluate.models
      - evaluate.maps
      - navigate.tune.set
      - dataset.patch
    outs:
      - data/maps:
          persist: true   # maps already computed are kept: an interrupted run resumes
    plots:
      - reports/maps:
          cache: false
  ceiling:
    # the approach probe: R walks toward sampled poses of test and val, the label ceiling
    # where the samples are and every classifier's expected accuracy there
    cmd: python -m quadtrav.ceiling
    deps:
      - data/terrains
      - data/datasets
      - data/models
      - data/evaluation/geometric.json
      - reports/dataset.json   # same-time and pose-matched d, shown beside the probe's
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
      - src/quadtrav/ceiling/__init__.py
      - src/quadtrav/ceiling/__main__.py
      - src/quadtrav/ceiling/config.py
      - src/quadtrav/ceiling/estimate.py
      - src/quadtrav/ceiling/figure.py
      - src/quadtrav/ceiling/stage.py
      - src/quadtrav/ceiling/walks.py
      - src/quadtrav/dataset/__init__.py
      - src/quadtrav/dataset/config.py
      - src/quadtrav/dataset/labels.py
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
      - src/quadtrav/terrain/__init__.py
      - src/quadtrav/terrain/figure.py
      - src/quadtrav/train/__init__.py
      - src/quadtrav/train/checkpoint.py
      - src/quadtrav/train/config.py
      - src/quadtrav/train/model.py
    params:
      - ceiling
      - robot
      - rollouts
      - dataset.same_patch
      - dataset.patch
      - evaluate.models
      - evaluate.threshold
    outs:
      - data/ceiling:
          persist: true   # terrains already walked are kept: an interrupted stage resumes
    metrics:
      - reports/ceiling.json:
          cache: false
    plots:
      - reports/ceiling.png:
          cache: false
  arrival:
    # label noise by arrival state: every labeled sample split by how the robot arrived at
    # its patch (nominal walking, warm-up, slow, tilted), per family, with the pose-matched
    # d and every classifier's test figures per group (conf/arrival/default.yaml)
    cmd: python -m quadtrav.arrival
    deps:
      - data/datasets
      - data/rollouts
      - data/evaluation
      - src/quadtrav/__init__.py
      - src/quadtrav/atomic.py
      - src/quadtrav/config.py
      - src/quadtrav/errors.py
      - src/quadtrav/figures.py
      - src/quadtrav/heightmap.py
      - src/quadtrav/npz.py
      - src/quadtrav/paths.py
      - src/quadtrav/tracking.py
      - src/quadtrav/arrival
      - src/quadtrav/dataset/__init__.py
      - src/quadtrav/dataset/config.py
      - src/quadtrav/dataset/labels.py
      - src/quadtrav/dataset/records.py
      - src/quadtrav/dataset/repeats.py
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/config.py
      - src/quadtrav/evaluate/metrics.py
      - src/quadtrav/rollouts/__init__.py
      - src/quadtrav/rollouts/config.py
      - src/quadtrav/rollouts/records.py
    params:
      - arrival
      - dataset.same_patch
      - rollouts.record_hz
      - evaluate.test_set
      - evaluate.threshold
    metrics:
      - reports/arrival.json:
          cache: false
    plots:
      - reports/arrival.png:
          cache: false
  compare:
    cmd: python -m quadtrav.evaluate.compare
    deps:
      - data/datasets
      - data/ablation
      - reports/metrics
      - reports/protocols.json
      - reports/ceiling.json
      - src/quadtrav/__init__.py
      - src/quadtrav/atomic.py
      - src/quadtrav/config.py
      - src/quadtrav/errors.py
      - src/quadtrav/figures.py
      - src/quadtrav/fingerprint.py
      - src/quadtrav/npz.py
      - src/quadtrav/paths.py
      - src/quadtrav/tracking.py
      - src/quadtrav/ablation/__init__.py
      - src/quadtrav/ablation/config.py
      - src/quadtrav/ceiling/__init__.py
      - src/quadtrav/ceiling/report.py
      - src/quadtrav/dataset/__init__.py
      - src/quadtrav/dataset/config.py
      - src/quadtrav/dataset/records.py
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/classifiers.py
      - src/quadtrav/evaluate/compare.py
      - src/quadtrav/evaluate/config.py
      - src/quadtrav/evaluate/figures.py
      - src/quadtrav/evaluate/geometric.py
      - src/quadtrav/evaluate/metrics.py
      - src/quadtrav/evaluate/scores.py
      - src/quadtrav/evaluate/stage.py
      - src/quadtrav/protocols/__init__.py
      - src/quadtrav/protocols/report.py
      - src/quadtrav/train/__init__.py
      - src/quadtrav/train/checkpoint.py
      - src/quadtrav/train/config.py
      - src/quadtrav/train/model.py
    params:
      - evaluate.test_set
      - evaluate.models
      - evaluate.threshold
      - evaluate.paper
      - ablation
      - models          # the cells' filters and optimizer names in the report's setup text
      - optimizers
    outs:
      - data/comparison:
          persist: true   # per-checkpoint test results, keyed by the checkpoint's hash
      - reports/comparison.md:
          cache: false
    metrics:
      - reports/comparison.json:
          cache: false
    plots:
      - reports/comparison.png:
          cache: false
  scaling:
    # test accuracy and AUC against training maps, from the ablation cells (compare's
    # figures); conf/profile/scaling.yaml adds the 30-, 120- and 240-map cells
    cmd: python -m quadtrav.evaluate.scaling
    deps:
      - reports/comparison.json
      - src/quadtrav/__init__.py
      - src/quadtrav/atomic.py
      - src/quadtrav/config.py
      - src/quadtrav/errors.py
      - src/quadtrav/figures.py
      - src/quadtrav/paths.py
      - src/quadtrav/tracking.py
      - src/quadtrav/ablation/__init__.py
      - src/quadtrav/ablation/config.py
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/config.py
      - src/quadtrav/evaluate/scaling.py
    params:
      - ablation.cells
      - protocols.setups
      - terrain.sets
      - evaluate.paper
    metrics:
      - reports/scaling.json:
          cache: false
    plots:
      - reports/scaling.png:
          cache: false
  navigate:
    cmd: python -m quadtrav.navigate
    deps:
      - data/terrains
      - data/maps
      - data/calibration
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
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/calibration.py
      - src/quadtrav/evaluate/geometric.py
      - src/quadtrav/maps/__init__.py
      - src/quadtrav/maps/format.py
      - src/quadtrav/navigate
      - src/quadtrav/robot
      - src/quadtrav/rollouts/__init__.py
      - src/quadtrav/rollouts/config.py
      - src/quadtrav/rollouts/figure.py
      - src/quadtrav/rollouts/records.py
      - src/quadtrav/rollouts/stage.py
      - src/quadtrav/rollouts/trials.py
      - src/quadtrav/terrain/__init__.py
      - src/quadtrav/terrain/figure.py
    params:
      - navigate
      - dwa
      - robot
      - rollouts.end
    metrics:
      - reports/navigation.json:
          cache: false
    outs:
      - data/navigation
      - reports/navigation.md:
          cache: false
    plots:
      - reports/navigation:
          cache: false
  summary:   # the result at a glance: what the README's first figure and table are made of
    cmd: python -m quadtrav.summary
    deps:
      - reports/metrics/baseline.json
      - reports/metrics/improved.json
      - reports/protocols_long/protocols.json   # the long curves' kept report (a profile's)
      - reports/ceiling.json
      - reports/arrival.json
      - reports/navigation.json
      - src/quadtrav/__init__.py
      - src/quadtrav/atomic.py
      - src/quadtrav/config.py
      - src/quadtrav/errors.py
      - src/quadtrav/figures.py
      - src/quadtrav/paths.py
      - src/quadtrav/tracking.py
      - src/quadtrav/protocols/__init__.py
      - src/quadtrav/protocols/report.py
      - src/quadtrav/summary
    metrics:
      - reports/summary.json:
          cache: false
    outs:
      - reports/summary.png:
          cache: false

# Plots across stages: `dvc plots show training-accuracy` (and `dvc plots diff` of experiments)
plots:
  - training-accuracy:
      title: Accuracy per epoch (train@baseline, train@improved, experiment)
      x: epoch
      y:
        reports/train/baseline_curves.csv: [train_acc, val_acc]
        reports/train/improved_curves.csv: [train_acc, val_acc]
        reports/experiment_curves.csv: [train_acc, val_acc]
