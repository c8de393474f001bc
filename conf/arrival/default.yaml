# Label noise by arrival state (`dvc repro arrival`, reports/arrival.json): every labeled
# sample of each set put in the state the robot was in as it reached the patch, judged
# over the second before it (lookback_s): nominal (it advanced at least min_advance_share
# of the flat-ground rate, its roll within max_roll_deg), or one of the rest: warm-up (that
# second reaches into the warm-up after the spawn), slow (stuck, stumbling), tilted.
sets: [val, test]
lookback_s: 1.0
# The thresholds: how the robot walks where the ground is flat, read off the validation set
# (never off test) by the rule of `choice`. On val (the run of 2026-12-24): 4,445 samples
# on flat patches; 5% of them advanced less than 0.885 of the flat-ground rate, 1% rolled
# more than 6.95 degrees. The report gives the rule's values beside these.
min_advance_share: 0.88
max_roll_deg: 7.0
choice:
  set: val
  flat_m: 0.02            # flat: every height of the patch within 2 cm of the ground under it
  advance_quantile: 0.05  # min_advance_share: this quantile of their advance shares
  roll_quantile: 0.99     # max_roll_deg: this quantile of their |roll|
