# Labels and patches. A sample is traversable when the robot advanced along its heading at
# least threshold_share of what it achieves on flat ground in window_s (measured by
# simulation each run: see reports/dataset.json "calibration"). reference: distance (the
# paper's wording) asks that this distance be reached at some time within the window,
# before any fall; time (IDSIA's) asks for it at the window's end with no fall in the
# window. The rule was chosen by measurement (rules, below): on val at the default scale,
# d 6.1% at 67% traversable, the lowest of the rules with a class balance in range
# (IDSIA's time rule, 1.5 s and 0.5: d 7.8%).
sets: [train60, train12, val, test]
label:
  window_s: 2.0
  threshold_share: 0.6   # 0.54 m ahead within 2 s (0.9 m in 2 s on flat ground)
  reference: distance
  warmup_s: 1.0          # start-up transient dropped
# Candidate label rules, compared every run on the rollouts of `sets` (reports/dataset.json
# "label_rules", figure reports/dataset/label_rules.png): each rule's pair disagreement d
# among repeats on the same patch and its traversable share. The best is the lowest d on
# the first set among the rules whose traversable share is inside traversable_range on
# every set (every set's class balance must stay in range; only the first set's d
# decides); the report says whether it is dataset.label (it never switches by itself).
rules:
  # d compared on val; the class balance checked on val and train60. Never the held-out
  # set (evaluate.test_set): the stage refuses it, so the test set chooses nothing.
  sets: [val, train60]
  traversable_range: [0.35, 0.70]
  candidates:
    - {window_s: 1.5, threshold_share: 0.5, reference: time}      # IDSIA's rule
    - {window_s: 1.0, threshold_share: 0.5, reference: time}
    - {window_s: 3.0, threshold_share: 0.5, reference: time}      # a longer window
    - {window_s: 1.0, threshold_share: 0.5, reference: distance}
    - {window_s: 1.5, threshold_share: 0.5, reference: distance}
    - {window_s: 1.5, threshold_share: 0.6, reference: distance}
    - {window_s: 2.0, threshold_share: 0.6, reference: distance}
    - {window_s: 3.0, threshold_share: 0.5, reference: distance}
patch:
  size: 32               # 32 x 32 samples: the CNN's input
  side_m: 1.6            # 0.05 m per sample, the map resolution
  ahead_m: 0.3           # covers 0.5 m behind the base centre to 1.1 m ahead
  heights: base          # metres above the ground under the robot (or mean, standard)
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
