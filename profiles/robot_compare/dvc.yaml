# The robots compared on val, a kept profile: the blind trot and the perceptive one (robot.
# perception.controller), the latter also on val maps of a harder span, each walk the val
# terrains under the pipeline's rollouts settings, their walks labeled by the pipeline's
# label rule, and the default robot chosen on val by label repeatability at a class
# balance in range (src/quadtrav/robot_compare/stage.py), each also walking the approach
# probe of val. About 60 minutes on 2 cores
# once the terrain stage has run; run it with
#   dvc repro --single-item profiles/robot_compare/dvc.yaml
# It writes data/robot_compare/ and reports/robot_compare/ (committed; docs/findings.md and
# docs/robot.md cite it).
stages:
  robot_compare:
    wdir: ../..
    cmd: python -m quadtrav.robot_compare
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
      - src/quadtrav/ceiling/__init__.py
      - src/quadtrav/ceiling/config.py
      - src/quadtrav/ceiling/estimate.py
      - src/quadtrav/ceiling/figure.py
      - src/quadtrav/ceiling/stage.py
      - src/quadtrav/ceiling/walks.py
      - src/quadtrav/dataset/__init__.py
      - src/quadtrav/dataset/calibrate.py
      - src/quadtrav/dataset/config.py
      - src/quadtrav/dataset/figure.py
      - src/quadtrav/dataset/labels.py
      - src/quadtrav/dataset/patches.py
      - src/quadtrav/dataset/records.py
      - src/quadtrav/dataset/repeats.py
      - src/quadtrav/dataset/rules.py
      - src/quadtrav/dataset/stage.py
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/classifiers.py
      - src/quadtrav/evaluate/config.py
      - src/quadtrav/evaluate/figures.py
      - src/quadtrav/evaluate/geometric.py
      - src/quadtrav/evaluate/metrics.py
      - src/quadtrav/evaluate/stage.py
      - src/quadtrav/robot
      - src/quadtrav/robot_compare
      - src/quadtrav/rollouts/__init__.py
      - src/quadtrav/rollouts/config.py
      - src/quadtrav/rollouts/figure.py
      - src/quadtrav/rollouts/records.py
      - src/quadtrav/rollouts/stage.py
      - src/quadtrav/rollouts/trials.py
      - src/quadtrav/terrain/__init__.py
      - src/quadtrav/terrain/families.py
      - src/quadtrav/terrain/figure.py
      - src/quadtrav/terrain/generate.py
      - src/quadtrav/terrain/metrics.py
      - src/quadtrav/terrain/stage.py
      - src/quadtrav/train/__init__.py
      - src/quadtrav/train/checkpoint.py
      - src/quadtrav/train/config.py
      - src/quadtrav/train/model.py
    params:
      - terrain
      - robot
      - rollouts
      - dataset
      - robot_compare
      - ceiling            # the approach probe's poses, repeats and seed
      - evaluate.test_set
    outs:
      - data/robot_compare:
          persist: true
      - reports/robot_compare:
          cache: false
          persist: true
