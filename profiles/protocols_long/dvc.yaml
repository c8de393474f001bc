# The long protocol curves, a kept profile: the pipeline's protocols stage with every run
# trained to its own plateau under the long budget of conf/protocols/long.yaml (patience two
# passes, up to 30), the params section protocols_long. About 3.5 hours of training on 2
# cores, so no stage of the default `dvc repro`; run it with
#   dvc repro profiles/protocols_long/dvc.yaml
# It writes data/protocols_long/ and reports/protocols_long/, committed and rendered by the
# docs (docs/results.md, "Evaluation protocols").
stages:
  protocols_long:
    wdir: ../..
    cmd: python -m quadtrav.protocols --section protocols_long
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
      - protocols_long
      - ablation.cells    # a setup names a cell: its model, training set and optimizer
      - models
      - optimizers
      - train
      - evaluate.test_set
      - evaluate.threshold
      - evaluate.paper
    # The reports (reports/protocols_long/: protocols.json and .png, curves.csv and .png,
    # leakage.png) are written and committed but not declared here: the default pipeline's
    # summary stage reads protocols.json as a committed input, and an output declared here
    # would pull this profile into every `dvc repro`. A rerun here changes the file, so the
    # next `dvc repro` reruns summary.
    outs:
      - data/protocols_long:
          persist: true   # runs already trained are kept: an interrupted stage resumes
