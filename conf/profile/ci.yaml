# @package _global_
# The CI regression profile: the whole pipeline, terrain through navigate, small but real.
#   quadtrav params +profile=ci        (python -m quadtrav.regression run composes it itself)
# Sized for `dvc repro` in about 10 minutes on a 2-core machine (measured from scratch: 8.5
# min idle), with enough data that the improved model's lead over the baseline is a
# measurement, not noise (about 10 points of test accuracy). Every seed stays at its default:
# the checks in .ci/regression.yaml must hold for the pipeline as it is, not for seeds
# picked to pass.
defaults:
  - override /terrain: small        # 6 x 6 m maps at 0.1 m (61 x 61 heights): ~10x fewer
                                    # hfield cells than the default maps, faster physics
  - override /ablation: ci          # two cells, one seed (a merge could not drop cells)
  - override /study: ci             # three levers, one seed
  - _self_

terrain:
  sets:
    train60: {maps: 16, seed: 60}          # every family twice: the improved model's data
    train12: {maps: 4, subset_of: train60} # a quarter of it, as 12 is a fifth of 60: the
                                           # baseline sees only hills, slopes, stairs, rough
    val: {maps: 8, seed: 16}               # every family once, for early stopping
    test: {maps: 8, seed: 24}              # every family once, held out (own seed)

rollouts:
  trials_per_map: 24          # the default minimum of trials per map
  simulated_s_per_map: 120.0  # ~1,400 labeled patches per map: 22k for train60, 5.7k for
                              # train12, 11k each for val and test; rollouts ~2 min
  duration_s: 10.0            # a trial crosses a 6 m map within about 10 s at 0.45 m/s
  batch_size: 24              # one lockstep batch covers a map's minimum of trials
  workers: 0                  # one process per core; trajectories do not depend on it

train:
  max_samples: 44000          # 2 passes of the CI train60 (~22k patches), 8 of train12 (~5.7k):
                              # the same updates for both, as in the default. The improved
                              # CNN peaked at epoch 1 of 4 with 80k, so more only costs time
  epoch_samples: 5500         # a check every quarter pass of the CI train60, as the default's
                              # of its train60; patience 3 checks as there
  progress_bar: false         # CI logs: a line per epoch instead of a redrawn bar

evaluate:
  bootstrap:
    resamples: 200            # intervals over 8 test terrains: 200 resamples suffice for CI
  maps:
    headings: 8               # 45-degree steps (default 32), so maps take seconds; the
                              # planner interpolates between headings
    stride: 4                 # every 4th lattice point: 0.2 m apart, as the default's 0.25 m

navigate:
  episodes_per_terrain: 6     # 48 episodes per source on the 8 test terrains: one episode
                              # is 2.1 points of success rate (with 16 it was 6.25, and a new
                              # machine moved the rate by one episode); ~1.5 min on 2 cores
  timeout_s: 30.0             # 2-4 m pairs: successes took 7-8 s on average, none timed out
  workers: 0                  # one process per core; episodes do not depend on it
  episodes:
    min_distance_m: 2.0       # a 6 m map with 1 m edge margins leaves a 4 x 4 m free square,
    max_distance_m: 4.0       # so the default 4-7 m pairs would rarely exist

experiment:                   # the `experiment` stage (dvc exp grids): the CI ablation's
  max_samples: 20000          # budget (conf/ablation/ci.yaml), so it checks the stage runs
  epoch_samples: 10000

protocols:                    # the CI ablation's two cells under every protocol, one seed,
  seeds: [0]                  # to a plateau of at most 3 passes checked every half pass:
  budget:                     # 6 short runs, two at a time
    checks_per_pass: 2
    patience_passes: 1
    max_passes: 3
  train_scored: 2000
  memorizer:
    content_queries: 300
  bootstrap: 200

ceiling:
  sets: [test]                # the approach probe on the 8 test terrains only,
  poses: 48                   # 6 poses per family,
  repeats: 4                  # 4 walks each: ~200 walks, about a minute on 2 cores
  bootstrap: 100
