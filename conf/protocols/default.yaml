# Evaluation protocols side by side (`dvc repro protocols`, reports/protocols.json and the
# protocol table of reports/comparison.md). Each of the paper's two setups (an ablation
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
# One budget rule for every run of every protocol: a check every 1/checks_per_pass pass over
# its own training part (validation, test and a training subsample scored each time),
# stopping after patience_passes without a better validation accuracy, at most max_passes.
# The pipeline's budget is short: a patience of 3/4 pass and a cap of two passes, so the
# stage stays within minutes on 2 cores. A random patch split rewards memorising
# near-copies, and memorising takes passes, so the leaky protocols' full gain shows only
# under the long curves' profile (conf/protocols/long.yaml, reports/protocols_long/: a
# patience of two passes, up to 30), which the README's verdict quotes.
budget:
  checks_per_pass: 4
  patience_passes: 0.75
  max_passes: 2
seeds: [0]
# Where the held-out-terrain rows come from. headline: the train stage's runs of the setups'
# models (train@baseline, train@improved: the same training, the whole training set validated
# on val), so they are not trained twice; each is then trained by the train stage's rule (a
# check every train.epoch_samples, patience train.patience checks, to its plateau: the
# improved model's best was check 7 of 10 at 2905a97, where this budget's cap of 2 passes
# stopped its row at check 8, still rising) and scored on test at its pick only. Needs
# seeds == [train.seed] and each setup's cell equal to its model's section. trained: trained
# here by the budget below, like every other row (the long curves' profile).
held_out_runs: headline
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
