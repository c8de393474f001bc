# The CI regression check's policy (python -m quadtrav.regression; README, "CI regression
# check"). Written by people only: `--update` rewrites .ci/reference_metrics.json, never this.
#
# kind no_drop: the measured value may fall at most `tolerance` below its committed reference
#   (a fraction: 0.01 = 1 percentage point); a rise always passes.
# kind above: the measured value must exceed the measured `than` by more than `margin`.
# file: a JSON metrics file of the work directory; key: a dotted path into it.
#
# What the tolerances rest on (CI profile, 2-core development machine, December 2026):
# - Re-runs are exact. Three from-scratch runs gave byte-identical terrains, rollouts and
#   datasets, the same training curves to every printed digit, and the same test and
#   navigation metrics, so on one machine any change of these numbers comes from a change
#   of code, config or dependencies.
# - What a harmless change can still move: anything that perturbs floating point or the
#   random streams (another CPU, a library upgrade, a refactor that draws random numbers in
#   another order) acts like another training seed. Seeds 0, 1, 2 of the improved CNN on the
#   CI data gave test accuracy 76.9, 77.9 and 78.3% (spread 1.4 points); seeds 0 and 1 of the
#   baseline 67.1 and 69.2% (2.1 points). The tolerances sit beyond those spreads, so they
#   fail on real regressions, not on seed-like noise.
profile: ci          # the pipeline runs on conf/profile/ci.yaml: +profile=ci

checks:
  improved_accuracy:
    kind: no_drop
    description: improved CNN, test accuracy
    file: reports/metrics/improved.json
    key: accuracy
    tolerance: 0.025   # 2.5 points: beyond the 1.4-point seed spread
  baseline_accuracy:
    kind: no_drop
    description: baseline CNN, test accuracy
    file: reports/metrics/baseline.json
    key: accuracy
    tolerance: 0.03    # 3 points: beyond the 2.1-point seed spread (4 training maps: noisier)
  improved_beats_baseline:
    kind: above
    description: improved CNN test accuracy above the baseline CNN's
    file: reports/metrics/improved.json
    key: accuracy
    than: {file: reports/metrics/baseline.json, key: accuracy}
    margin: 0.0        # the paper's claim, strictly (measured lead: about 10 points)
  improved_beats_geometric:
    kind: above
    description: improved CNN test accuracy above the geometric baseline's
    file: reports/metrics/improved.json
    key: accuracy
    than: {file: reports/metrics/geometric.json, key: accuracy}
    margin: 0.0        # a learned map must beat slope/roughness filters (lead: 3.3 points)
  navigation_success_improved:
    kind: no_drop
    description: navigation success with the improved CNN's map
    file: reports/navigation.json
    key: sources.improved.success_rate
    tolerance: 0.0625  # one episode of the 16 may flip; two or more fewer successes fail
