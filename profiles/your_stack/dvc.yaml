# "Use it in your stack" on one elevation model, a kept profile: the sample site's GeoTIFF
# (quadtrav sample-dem) imported, mapped by the default pipeline's improved CNN in each
# format planners read, the CNN exported to ONNX, and a route planned and walked on the
# site on three maps (improved CNN, geometric baseline, the goal alone). About 3 minutes
# on 2 cores once the default pipeline has run (it reads the improved checkpoint, the
# geometric baseline, the calibration and the navigate stage's planner settings); run it with
#   dvc repro --single-item profiles/your_stack/dvc.yaml
# It writes data/your_stack/ (the site's GeoTIFF and heightmap, the ONNX file, the grid_map
# and GeoTIFF maps) and reports/your_stack/ (the nav2 map, the ONNX metadata, the three
# routes), committed and shown in docs/your-stack.md.
stages:
  your_stack:
    wdir: ../..
    cmd:
      - python -m quadtrav.cli sample-dem data/your_stack/site.tif
      - python -m quadtrav.cli import-heightmap data/your_stack/site.tif --out data/your_stack/site.npz
      - python -m quadtrav.cli traversability-map data/your_stack/site.npz --checkpoint data/models/improved/best.ckpt --out reports/your_stack/nav2 --format nav2
      - python -m quadtrav.cli traversability-map data/your_stack/site.npz --checkpoint data/models/improved/best.ckpt --out data/your_stack/grid_map --format grid_map
      - python -m quadtrav.cli traversability-map data/your_stack/site.npz --checkpoint data/models/improved/best.ckpt --out data/your_stack/geotiff --format geotiff
      - python -m quadtrav.cli export-model data/models/improved/best.ckpt --out data/your_stack/improved.onnx --metadata-json reports/your_stack/onnx.json
      - python -m quadtrav.cli plan data/your_stack/site.npz --start 1.5,2.5 --goal 8.5,5.0 --source data/models/improved/best.ckpt --out reports/your_stack/plan_improved --gif
      - python -m quadtrav.cli plan data/your_stack/site.npz --start 1.5,2.5 --goal 8.5,5.0 --source geometric --out reports/your_stack/plan_geometric
      - python -m quadtrav.cli plan data/your_stack/site.npz --start 1.5,2.5 --goal 8.5,5.0 --source none --out reports/your_stack/plan_none
    deps:
      - data/models/improved/best.ckpt
      - data/evaluation/geometric.json
      - data/calibration
      - reports/navigation.json   # the planner settings the navigate stage chose on val
      - src/quadtrav/__init__.py
      - src/quadtrav/atomic.py
      - src/quadtrav/cli.py
      - src/quadtrav/cluster.py
      - src/quadtrav/config.py
      - src/quadtrav/errors.py
      - src/quadtrav/figures.py
      - src/quadtrav/fingerprint.py
      - src/quadtrav/heightmap.py
      - src/quadtrav/npz.py
      - src/quadtrav/parallel.py
      - src/quadtrav/paths.py
      - src/quadtrav/plan.py
      - src/quadtrav/progress.py
      - src/quadtrav/stage_times.py
      - src/quadtrav/tracking.py
      - src/quadtrav/ceiling/__init__.py
      - src/quadtrav/ceiling/report.py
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
      - src/quadtrav/docs
      - src/quadtrav/evaluate/__init__.py
      - src/quadtrav/evaluate/calibration.py
      - src/quadtrav/evaluate/classifiers.py
      - src/quadtrav/evaluate/config.py
      - src/quadtrav/evaluate/figures.py
      - src/quadtrav/evaluate/geometric.py
      - src/quadtrav/evaluate/heightmap_eval.py
      - src/quadtrav/evaluate/metrics.py
      - src/quadtrav/evaluate/stage.py
      - src/quadtrav/export
      - src/quadtrav/maps/__init__.py
      - src/quadtrav/maps/compute.py
      - src/quadtrav/maps/dense.py
      - src/quadtrav/maps/figure.py
      - src/quadtrav/maps/format.py
      - src/quadtrav/maps/lattice.py
      - src/quadtrav/navigate/__init__.py
      - src/quadtrav/navigate/closed_loop.py
      - src/quadtrav/navigate/config.py
      - src/quadtrav/navigate/dwa.py
      - src/quadtrav/navigate/dwa_config.py
      - src/quadtrav/navigate/episodes.py
      - src/quadtrav/navigate/stage.py
      - src/quadtrav/navigate/statistics.py
      - src/quadtrav/protocols/__init__.py
      - src/quadtrav/protocols/report.py
      - src/quadtrav/robot
      - src/quadtrav/robot_compare/__init__.py
      - src/quadtrav/robot_compare/report.py
      - src/quadtrav/rollouts/__init__.py
      - src/quadtrav/rollouts/config.py
      - src/quadtrav/rollouts/figure.py
      - src/quadtrav/rollouts/records.py
      - src/quadtrav/rollouts/render.py
      - src/quadtrav/rollouts/stage.py
      - src/quadtrav/rollouts/trials.py
      - src/quadtrav/terrain/__init__.py
      - src/quadtrav/terrain/figure.py
      - src/quadtrav/terrain/geotiff.py
      - src/quadtrav/terrain/importer.py
      - src/quadtrav/terrain/sample_site.py
      - src/quadtrav/train/__init__.py
      - src/quadtrav/train/checkpoint.py
      - src/quadtrav/train/config.py
      - src/quadtrav/train/model.py
    params:
      - dataset.patch
      - evaluate.maps
      - robot
      - dwa
      - navigate
      - rollouts.end
    outs:
      - data/your_stack
      - reports/your_stack:
          cache: false
