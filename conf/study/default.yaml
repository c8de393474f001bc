# The classifier study (`dvc repro study`, docs/results.md "The classifier study"): what the
# CNN is shown and how it learns, one lever at a time, each a whole recipe trained for every
# architecture and seed under the ablation's budget, chosen on val (study.json's "adopt"),
# reported on test.
#
# Cost: one lever is 3 seeds x (~25 s baseline + ~105 s improved) on 2 CPU cores, ~7 min on
# the Intel development machine, ~11 min on an AMD EPYC (~55 s + ~165 s).
seeds: ${ablation.seeds}
max_samples: ${ablation.max_samples}
epoch_samples: ${ablation.epoch_samples}
patience: ${ablation.patience}
setups:   # the paper's two architectures, each with its own data and optimizer
  baseline: {model: baseline, train_set: train12, optimizer: adadelta}
  improved: {model: improved, train_set: train60, optimizer: adam}
reference: paper
levers:
  paper:
    about: the paper's recipe on the default patch
    patch: {size: 32, side_m: 1.6, ahead_m: 0.3}   # 0.5 m behind to 1.1 m ahead, 0.05 m
  ahead-1.9m:
    about: the patch reaching 1.9 m ahead, resized to 32 x 32
    # 0.5 m behind to 1.9 m ahead and 1.2 m to each side, sampled at 0.075 m: the ground
    # that decides a label (up to about 1.3 m ahead) and beyond, at the CNN's input size
    patch: {size: 32, side_m: 2.4, ahead_m: 0.7}
  mirror:
    about: left-right mirror augmentation
    mirror: true
  # Next, each a whole recipe too (the code is in; one lever costs ~11 min here):
  # soft:
  #   about: soft targets (the walks' success fraction p)
  #   target: soft
  # cosine-decay:
  #   about: cosine learning rate and weight decay 1e-4
  #   schedule: cosine
  #   weight_decay: 1.0e-4
test_set: ${evaluate.test_set}
threshold: ${evaluate.threshold}
