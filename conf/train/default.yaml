# Trainer settings shared by every model (train@baseline and train@improved).
#
# Budget, for `dvc repro` of both models in well under 45 min on 2 CPU cores: every run sees
# at most max_samples training patches, i.e. epochs = min(max_epochs, ceil(max_samples /
# training patches)). 1.75M is 8 epochs of the default train60 (241,604 patches) and 37 of
# train12 (48,103), the same number of updates for every dataset, so the architecture x dataset grid
# compares like with like (IDSIA's model saw ~750k samples). At the measured ~1,200
# samples/s (improved) and ~5,000 (baseline) on 32 x 32 patches that is ~25 min for
# improved on train60 and ~6 min for the baseline on train12, plus a validation pass per
# epoch (~0.5 min per epoch for improved, ~5 s for the baseline).
seed: 0
max_samples: 1750000
epoch_samples: 0       # samples per epoch; 0 = one full pass over the training set
max_epochs: 100        # a cap; the sample budget above sets the epochs in practice
# Early stopping, chosen from the measured curves (reports/train/<model>_curves.csv of the
# run at commit a61dc5a, patience 5): val accuracy by epoch, improved on train60 84.6, 84.5,
# 83.2, 82.6, 83.8, 82.8% (best at 1, then it overfits: train accuracy climbs 84 -> 89%);
# baseline on train12 80.9, 78.4, 81.6, 80.7, 81.2, 79.4, 80.9, 80.0% (best at 3). No epoch
# after the third beat an earlier best, so patience 2 stops improved after epoch 3 and the
# baseline after 5 (was 6 and 8) with the same best epoch and, training being
# deterministic, the same weights: about 15 of improved's 30 min saved.
# The first run with it (at 8617652, channels-last weights: the same training with its
# float sums reordered, so a new draw of the weights): improved 84.42, 84.45, 83.55, 83.29%
# (best at 2, stopped after 4), baseline 81.52, 78.81, 81.54, 80.98, 80.85% (best at 3,
# stopped after 5); 6.8 and 0.5 min.
patience: 2            # epochs without a better val accuracy before stopping early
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
