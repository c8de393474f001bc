# Labels and patches. A sample is traversable when the robot advanced along its heading,
# over the next window_s, at least threshold_share of what it achieves on flat ground in the
# same window (measured by simulation each run: see reports/dataset.json "calibration"),
# and did not fall within the window.
sets: [train60, train12, val, test]
label:
  window_s: 1.5          # IDSIA's window
  threshold_share: 0.5
  warmup_s: 1.0          # start-up transient dropped
patch:
  size: 32               # 32 x 32 samples: the CNN's input
  side_m: 1.6            # 0.05 m per sample, the map resolution
  ahead_m: 0.3           # covers 0.5 m behind the base centre to 1.1 m ahead
calibration:
  robots: 8
  duration_s: 10.0
# Repeats of one start (rollouts.repeats) on the same patch: same time of the walk, bases
# within xy_m, headings within yaw_deg. A patch's label is the majority of the walks on it
# (p > 0.5; a tie keeps the sample's own outcome), and reports/dataset.json gives the pair
# disagreement d among them with the accuracy ceiling [1 - d, 1 - d / 2].
same_patch:
  xy_m: 0.10
  yaw_deg: 5.0
# Class balance: none keeps every labeled sample; undersample (explicit, seeded, never
# silent) drops samples of the larger class until both are equal, in train_sets only: the
# sets models train on (models.*.train_set, ablation.cells.*.train_set). The list is kept
# here, in step with them (a test checks), so the dataset stage depends on its own section
# alone. Every other set (val, test) keeps its natural balance: its metrics are measured on
# the terrain as it is. reports/dataset.json says, per set, whether it was undersampled and
# its class balance before ("natural") and after.
balance: none
train_sets: [train60, train12]
seed: 0
