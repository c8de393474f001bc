# The ablation grid of the CI profile (conf/profile/ci.yaml): the paper's two cells only, three
# seeds, a small budget, so that the compare stage runs end to end in about a minute. The cell
# names are the default grid's, which evaluate.paper refers to.
seeds: [0, 1, 2]        # three seeds: the CI regression check reads each cell's mean over
                        # them (reports/comparison.json), a steadier figure than one run
max_samples: 20000      # a quarter of the CI headline budget (train.max_samples)
epoch_samples: 10000    # two validation checks per run, as in the default grid
patience: 2             # no early stop within the budget: the better check counts
workers: 0            # seeds side by side, one torch thread each; 0 = one per core
cells:
  baseline-train12-adadelta: {model: baseline, train_set: train12, optimizer: adadelta}
  improved-train60-adam: {model: improved, train_set: train60, optimizer: adam}
