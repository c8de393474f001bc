# The classifier study (`dvc repro study`, docs/results.md "The classifier study"): what the
# CNN is shown and how it learns, one lever at a time, each a whole recipe trained for every
# architecture and seed under the ablation's budget, chosen on val (study.json's "adopt"),
# reported on test.
#
# Cost: one lever at 32 x 32 is 3 seeds x (baseline + improved) on 2 CPU cores, with the
# test scoring: ~7 min on the Intel development machine, 10-22 min on an AMD EPYC (the five
# levers below took 51 min there on 2026-12-22, 14:46-15:38 UTC; the first four had taken
# 91 min in an earlier session on the same kind of CPU). The 48 x 48 lever took 47 min, the
# deep CNN 5.7x slower a seed than at 32 x 32.
seeds: ${ablation.seeds}
max_samples: ${ablation.max_samples}
epoch_samples: ${ablation.epoch_samples}
patience: ${ablation.patience}
setups:   # the paper's two architectures, each with its own data and optimizer
  baseline: {model: baseline, train_set: train12, optimizer: adadelta}
  improved: {model: improved, train_set: train60, optimizer: adam}
# The reference is the project's own recipe (train.mirror adopted at 66eecd2, chosen here on
# val at a62ab31); every other lever changes one thing of it, so a lever that wins is one
# step ahead of what the pipeline trains today.
reference: mirror
levers:
  mirror:
    about: the project's recipe, the paper's with left-right mirror augmentation
    # 0.5 m behind to 1.1 m ahead, 0.05 m per sample, heights above the ground under the robot
    patch: {size: 32, side_m: 1.6, ahead_m: 0.3, heights: base}
    mirror: true
  paper:
    about: the paper's recipe, no augmentation
  soft:
    about: soft targets (the walks' success fraction p)
    mirror: true
    target: soft
  cosine-decay:
    about: cosine learning rate and weight decay 1e-4
    mirror: true
    schedule: cosine
    weight_decay: 1.0e-4
  heights-standard:
    about: each patch less its mean, in units of its standard deviation
    # the seed paper's "each patch was normalized" read literally: it loses the patch's
    # scale (a 3x steeper ramp gives the same patch), floored at 1 cm so flat stays flat
    patch: {size: 32, side_m: 1.6, ahead_m: 0.3, heights: standard}
    mirror: true
  ahead-1.9m-48:
    about: the patch reaching 1.9 m ahead at the map's 0.05 m (48 x 48)
    # 0.5 m behind to 1.9 m ahead and 1.2 m to each side: the ground that decides a label
    # (up to about 1.3 m ahead) and beyond. Resized to 32 x 32 instead (0.075 m) it lost
    # for both setups at a62ab31 (reports/study.json there: -1.1 +- 1.0 and -0.4 +- 0.2)
    patch: {size: 48, side_m: 2.4, ahead_m: 0.7, heights: base}
    mirror: true
test_set: ${evaluate.test_set}
threshold: ${evaluate.threshold}
