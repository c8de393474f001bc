# The ablation grid (`dvc repro ablation`, one stage per cell): the paper changes the data
# (12 -> 60 maps), the architecture (5-5-5 -> 32-64-128 with batchnorm and dropout) and the
# optimizer (Adadelta -> Adam) at once. Each cell changes them apart, and trains every seed.
#
# Budget: every cell, whatever its training set, sees the same max_samples in epochs of
# epoch_samples fresh random patches (one validation pass on the whole val set after each),
# so cells differ only in what the cell names, never in compute. That is ~1/9 of the
# headline models' budget (train.max_samples), so that 18 runs fit in about 45 min on 2 CPU
# cores; the headline models (train@baseline, train@improved) keep the full budget.
seeds: [0, 1, 2]
max_samples: 200000   # 0.8 passes over train60, 3.8 over train12
epoch_samples: 100000 # two validation checks per run, equally spaced for every cell
patience: 2           # no early stop within the budget: the better of the two checks counts
workers: 0            # seeds side by side, one torch thread each; 0 = one per core
cells:
  # the 2 x 2 (architecture x data), each with the paper's optimizer for its architecture
  baseline-train12-adadelta: {model: baseline, train_set: train12, optimizer: adadelta}
  baseline-train60-adadelta: {model: baseline, train_set: train60, optimizer: adadelta}
  improved-train12-adam: {model: improved, train_set: train12, optimizer: adam}
  improved-train60-adam: {model: improved, train_set: train60, optimizer: adam}
  # the optimizer swapped, on each architecture's own dataset
  baseline-train12-adam: {model: baseline, train_set: train12, optimizer: adam}
  improved-train60-adadelta: {model: improved, train_set: train60, optimizer: adadelta}
