# Evaluation protocols side by side (`dvc repro protocols`, reports/protocols.json and the
# protocol table of reports/comparison.md). Each of the paper's two setups, an ablation cell
# (its architecture, training set, optimizer, budget and seeds, ablation.seeds), is trained
# and scored under each protocol, early stopping on that protocol's own validation data:
#   terrains: held-out terrains, our headline: the cell's own seeds (data/ablation/),
#             validated on val, scored on the held-out test set (evaluate.test_set)
#   trajectories: whole starts of the training maps held out (IDSIA's released protocol):
#             per map a seeded holdout_share of its starts (every repeat of a start goes
#             with it), half to validation, half to test; the training maps only
#   patches: a seeded random split of the training maps' patches (the plain reading of the
#             paper): fractions train / validation / test
#   patches_test_as_val: as patches, with the test split also the validation data for early
#             stopping (what IDSIA's released code does)
setups:
  baseline: baseline-train12-adadelta   # the paper's 82% model: 12 maps, 5-5-5, Adadelta
  improved: improved-train60-adam       # the paper's 96% model: 60 maps, 32-64-128, Adam
protocols: [terrains, trajectories, patches, patches_test_as_val]
holdout_share: 0.2
fractions: [0.8, 0.1, 0.1]
# leakage: the share of test patches with a training patch of the same map within these
leakage:
  xy_m: 0.05
  yaw_deg: 5.0
bootstrap: 1000   # resamples of test terrains for each accuracy's 95% interval
seed: 0           # of the splits (the training seeds are ablation.seeds)
