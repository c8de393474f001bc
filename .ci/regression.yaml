# The CI regression check's policy (python -m quadtrav.regression; docs/reproducibility.md, "CI regression
# check"). Written by people only: `--update` rewrites .ci/reference_metrics.json, never this.
#
# kind no_drop: the measured value may fall at most `tolerance` below its committed reference
#   (a fraction: 0.01 = 1 percentage point); a rise always passes.
# kind above: the measured value must exceed the measured `than` by more than `margin`.
# file: a JSON metrics file of the work directory; key: a dotted path into it.
#
# What the tolerances rest on (CI profile, 2-core machines, December 2026):
# - On one machine re-runs are exact (byte-identical terrains, rollouts and datasets, the same
#   metrics), so there any move comes from a change of code, config or dependencies.
# - Another machine is not exact: its rollouts differed in 0.2% of the samples, and training
#   on data that differs at all, or on another BLAS, takes another path of weights, as
#   another training seed does. Measured: the references of the first CI profile were
#   recorded on one machine (improved 76.85%, baseline 67.10%, navigation 7/16); the same
#   commit on this one gave 78.81%, 67.21%, 8/16.
# - So the spread over training seeds is what a new machine can move:
#   `python -m quadtrav.regression spread --seeds 0 1 2 3` (train.seed 0-3, this machine):
#   improved 78.81 78.15 79.52 80.28%; baseline 67.21 67.17 69.45 70.26%; navigation (48
#   episodes) 50.0 43.8 47.9 43.8%. With the other machine's seeds 0-2 of the improved CNN
#   (76.9 77.9 78.3%) and 0-1 of the baseline (67.1 69.2%): sd s = 1.12 points (improved,
#   7 runs), 1.40 (baseline, 6 runs), 3.13 (navigation, 4 runs).
# - Rule: a reference and a new run are each one such draw, so their difference has sd
#   s * sqrt(2); a tolerance of 3 * sqrt(2) * s fails a harmless change about once in 700.
# - A new draw of the data (rollouts.seed as well: --vary train.seed rollouts.seed, seeds
#   0-3) moves far more (improved sd 2.2, baseline 4.0 points: 4 training maps, 8 test
#   terrains), but no machine redraws the robots' starts; it is not what these guard.
# - Steadier figures: navigation runs 48 episodes (6 per test terrain; 16 left one episode
#   at 6.25 points), and the improved-train60-adam ablation cell's mean over 3 seeds is
#   checked as well (its seeds spread sd 1.39 points in one run, so its mean has sd 0.80).
#   The baseline cell's seeds spread 2.93 points at the ablation's 20k-sample budget, so its
#   mean is no steadier than the headline baseline, and is not checked.
profile: ci          # the pipeline runs on conf/profile/ci.yaml: +profile=ci

checks:
  improved_accuracy:
    kind: no_drop
    description: improved CNN, test accuracy
    file: reports/metrics/improved.json
    key: accuracy
    tolerance: 0.05    # 3 * sqrt(2) * 1.12 = 4.75 points
  baseline_accuracy:
    kind: no_drop
    description: baseline CNN, test accuracy
    file: reports/metrics/baseline.json
    key: accuracy
    tolerance: 0.06    # 3 * sqrt(2) * 1.40 = 5.95 points
  improved_beats_baseline:
    kind: above
    description: improved CNN test accuracy above the baseline CNN's
    file: reports/metrics/improved.json
    key: accuracy
    than: {file: reports/metrics/baseline.json, key: accuracy}
    margin: 0.0        # the paper's claim, strictly (lead 10.0-11.6 points over training
                       # seeds, sd 0.76; 5.7-11.6 over new draws of the data)
  improved_beats_geometric:
    kind: above
    description: improved CNN test accuracy above the geometric baseline's
    file: reports/metrics/improved.json
    key: accuracy
    than: {file: reports/metrics/geometric.json, key: accuracy}
    margin: 0.0        # a learned map must beat slope/roughness filters (lead 3.9-6.1
                       # points over training seeds, sd 0.92)
  improved_cell_accuracy:
    kind: no_drop
    description: improved-train60-adam cell, mean test accuracy over its 3 seeds
    file: reports/comparison.json
    key: cells.improved-train60-adam.mean.accuracy
    tolerance: 0.035   # 3 * sqrt(2) * 1.39 / sqrt(3) = 3.4 points
  navigation_success_improved:
    kind: no_drop
    description: navigation success with the improved CNN's map
    file: reports/navigation.json
    key: sources.improved.success_rate
    tolerance: 0.135   # 3 * sqrt(2) * 3.13 = 13.3 points: 6 of 48 episodes may flip, 7 fail
