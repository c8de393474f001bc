# The classifier study of the CI profile (conf/profile/ci.yaml): the reference, one training
# lever and one patch lever, one seed, the CI ablation's budget: it checks that the stage runs
# end to end (the default study and its levers: conf/study/default.yaml).
seeds: [0]
max_samples: ${ablation.max_samples}
epoch_samples: ${ablation.epoch_samples}
patience: ${ablation.patience}
setups:
  baseline: {model: baseline, train_set: train12, optimizer: adadelta}
  improved: {model: improved, train_set: train60, optimizer: adam}
reference: mirror
levers:
  mirror:
    about: the project's recipe, the paper's with left-right mirror augmentation
    patch: {size: 32, side_m: 1.6, ahead_m: 0.3, heights: base}
    mirror: true
  paper:
    about: the paper's recipe, no augmentation
  heights-standard:
    about: each patch less its mean, in units of its standard deviation
    patch: {size: 32, side_m: 1.6, ahead_m: 0.3, heights: standard}
    mirror: true
test_set: ${evaluate.test_set}
threshold: ${evaluate.threshold}
