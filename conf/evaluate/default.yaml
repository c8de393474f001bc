# The evaluate stage: every classifier on the held-out test terrains.
test_set: test
models: [baseline, improved]   # trained checkpoints, data/models/<model>/best.ckpt
threshold: 0.5                 # P(traversable) >= threshold: called traversable
geometric:
  fit_set: train60             # the geometric baseline's thresholds are fitted here only
bootstrap:
  resamples: 1000              # resampling whole test terrains (patches of one are correlated)
  level: 0.95
  seed: 0
maps:
  headings: 32                 # IDSIA's 32 headings; the map's minimum is over all of them
  stride: 5                    # every 5th lattice point: 0.25 m apart (the patch samples are 0.05 m)
# The paper's Table 1 (Bonde 2025), beside our figures in reports/comparison.md: each row's
# accuracy and the ablation cell that matches its model, data and optimizer.
paper:
  baseline: {accuracy: 0.82, cell: baseline-train12-adadelta, setup: "12 heightmaps, 5-5-5, Adadelta"}
  improved: {accuracy: 0.96, cell: improved-train60-adam, setup: "60 heightmaps, 32-64-128, Adam"}
