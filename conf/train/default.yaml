# Trainer settings shared by every model (train@baseline and train@improved).
#
# Budget: every run sees at most max_samples training patches, in checks of epoch_samples
# fresh random patches (one validation pass over train.val_set after each), the same count
# for every training set, so the architecture x dataset grid compares like with like.
seed: 0
max_samples: 1750000   # a cap (5 passes of train60, 26 of train12); patience ends runs first
# A validation check every epoch_samples fresh random patches: a quarter pass of train60
# (352,274 patches), the same count for either training set, and patience in checks. With a
# check per whole pass (epoch_samples 0) and patience 2, the improved model's best was its
# second of four passes (val 84.23, 84.32, 83.89, 84.23%, reports/train/ at e7d963a) and the
# baseline's its first of three (82.31, 80.13, 77.60%): half or more of each run confirmed a
# best already found. A quarter-pass check finds the best within a quarter pass, and
# patience 3 stops three quarters of a pass of train60 after it.
epoch_samples: 88000   # samples per check; 0 = one full pass over the training set
max_epochs: 100        # a cap; the sample budget above sets the checks in practice
patience: 3            # checks without a better val accuracy before stopping early
batch_size: 256
val_set: val           # other terrains than any training set: no patch-level split
num_workers: 0         # batches are one indexing call; loader processes would take the cores
accelerator: auto      # a GPU when there is one, else the CPU
deterministic: true    # torch.use_deterministic_algorithms: same seed, same weights
num_threads: 2         # torch CPU threads (0 = torch's default, one per core)
progress_bar: true
# The loss's target: hard (cross-entropy on the hard label, the paper's setting) or soft
# (on the success fraction p of the repeated walks over each patch, dataset files' "p").
# Accuracy is always measured against the hard label.
target: hard
# Left-right mirror augmentation: each training patch mirrored across the heading axis with
# probability 1/2 (the robot and its trot are symmetric; docs/results.md, "The classifier
# study"). Off is the paper's setting. On by default: the study (reports/study.json, run
# a62ab31) found it ahead of the paper's recipe on val by more than the seed spread for the
# baseline (+0.4 +- 0.3 points) and level for the improved model (+0.2 +- 0.3): its `adopt`.
mirror: true
# The learning rate: constant (the paper's setting) or cosine, annealed to zero over the
# run's whole sample budget.
schedule: constant
