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
reference: paper
levers:
  paper:
    about: the paper's recipe on the default patch
    patch: {size: 32, side_m: 1.6, ahead_m: 0.3}
  mirror:
    about: left-right mirror augmentation
    mirror: true
  ahead-1.9m:
    about: the patch reaching 1.9 m ahead, resized to 32 x 32
    patch: {size: 32, side_m: 2.4, ahead_m: 0.7}
test_set: ${evaluate.test_set}
threshold: ${evaluate.threshold}
