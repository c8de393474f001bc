# The ablation grid of the scaling profile (conf/profile/scaling.yaml): the paper's two
# setups (the shallow CNN with Adadelta, the deep one with Adam) at each of the five sizes of
# training maps, under the default grid's seeds and budget (conf/ablation/default.yaml), so
# each point of the curve is comparable with the default's cells of the same name. The
# default's optimizer swaps (baseline-train12-adam, improved-train60-adadelta) are no point
# of the curve and stay out: a profile's merge could not drop them, so the grid is its own.
seeds: [0, 1, 2]
max_samples: 200000
epoch_samples: 100000
patience: 2
workers: 0            # seeds side by side, one torch thread each; 0 = one per core
cells:
  baseline-train12-adadelta: {model: baseline, train_set: train12, optimizer: adadelta}
  baseline-train30-adadelta: {model: baseline, train_set: train30, optimizer: adadelta}
  baseline-train60-adadelta: {model: baseline, train_set: train60, optimizer: adadelta}
  baseline-train120-adadelta: {model: baseline, train_set: train120, optimizer: adadelta}
  baseline-train240-adadelta: {model: baseline, train_set: train240, optimizer: adadelta}
  improved-train12-adam: {model: improved, train_set: train12, optimizer: adam}
  improved-train30-adam: {model: improved, train_set: train30, optimizer: adam}
  improved-train60-adam: {model: improved, train_set: train60, optimizer: adam}
  improved-train120-adam: {model: improved, train_set: train120, optimizer: adam}
  improved-train240-adam: {model: improved, train_set: train240, optimizer: adam}
