# The long protocol curves, a kept profile (`dvc repro profiles/protocols_long/dvc.yaml`,
# reports/protocols_long/): the pipeline's protocols (conf/protocols/default.yaml) with
# every run trained to its own plateau under a patience of two passes and a cap of 30, the
# budget the verdict on the paper's 96% rests on (docs/results.md). About 3.5 hours of
# training on 2 cores, so it is no stage of the default `dvc repro`. Each of the paper's two setups (an ablation
# cell's architecture, training set and optimizer) is trained and scored under each
# protocol, on that protocol's own validation data:
#   terrains: held-out terrains, our headline: the whole training set, validated on val
#             (train.val_set), scored on the held-out test set (evaluate.test_set)
#   trajectories: whole starts of the training maps held out (IDSIA's released protocol):
#             per map a seeded holdout_share of its starts (every repeat of a start goes
#             with it), half to validation, half to test; the training maps only
#   patches: a seeded random split of the training maps' patches (the plain reading of the
#             paper): fractions train / validation / test
#   patches_test_as_val: as patches, the check picked by the test split (what IDSIA's
#             released code does: it passes the test arrays as validation data)
setups:
  baseline: baseline-train12-adadelta   # the paper's 82% model: 12 maps, 5-5-5, Adadelta
  improved: improved-train60-adam       # the paper's 96% model: 60 maps, 32-64-128, Adam
protocols: [terrains, trajectories, patches, patches_test_as_val]
holdout_share: 0.2
fractions: [0.8, 0.1, 0.1]
# One budget rule for every run of every protocol: a random patch split rewards memorising
# near-copies, and memorising takes passes (the shallow baseline, given 3.7 passes of
# train12's patch split under the ablation's 200k samples, gained 9 points over held-out
# terrain; the deep model, given 0.7 of train60's, gained 2). So each run trains to its own
# validation plateau: a check every 1/checks_per_pass pass over its own training part
# (validation, test and a training subsample scored each time), stopping after
# patience_passes without a better validation accuracy, at most max_passes.
budget:
  checks_per_pass: 4
  patience_passes: 2
  max_passes: 30
# every seed of every setup and split to its own plateau. One seed: on the 2-core machine the
# deep model's patch-split run alone took 79 min to its plateau (81 checks of about a minute,
# 20 passes; the cap of 30 would be about 2 hours), so three seeds of every run do not fit;
# held-out terrains and trajectories were also trained on seeds 1 and 2 (docs/results.md)
seeds: [0]
held_out_runs: trained # the held-out-terrain rows trained here to the long plateau, as every row
train_scored: 10000    # training patches scored at every check in evaluation mode (seeded)
workers: 0             # trainings side by side, one torch thread each; 0 = one per core
# leakage: the share of test patches with a training patch of the same map within each
# radius and yaw_deg of its pose; the protocol table quotes reference_m
leakage:
  radii_m: [0.025, 0.05, 0.10]
  yaw_deg: 5.0
  reference_m: 0.05
# the memorizer, which learns nothing: each test patch takes the label of its nearest
# training patch of the same map in pose space (x, y and the heading, metres_per_degree
# weighing 5 degrees like 5 cm), and, for content_queries test patches (seeded), of its
# nearest training patch by height content (L2 over the patch, any map)
memorizer:
  metres_per_degree: 0.01
  content_queries: 2000
bootstrap: 1000   # resamples of test terrains for each accuracy's 95% interval
seed: 0           # of the splits and subsamples (the training seeds are `seeds`)
