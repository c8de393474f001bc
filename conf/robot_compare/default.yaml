# The robots compared on val (`dvc repro --single-item profiles/robot_compare/dvc.yaml`,
# reports/robot_compare/): each robot, a controller of robot.perception and optionally a
# terrain difficulty of its own, walks the terrains of `set` under the same rollouts
# settings, its walks labeled by the dataset stage's rule, and the default robot is chosen
# on that set (never test) by the label rules' own criterion: of the robots whose natural
# traversable share lies in dataset.rules.traversable_range, the one with the lower
# single-walk pair disagreement d.
set: val
# each robot also walks the approach probe of the set (the ceiling stage's walks and
# estimates under the ceiling section's poses, repeats and seed): its label ceiling and d
probe: true
robots:
  blind: {controller: blind}
  perceptive: {controller: perceptive}
  # on the pipeline's maps ([0.5, 1]) the perceptive robot's val was 76.6% traversable
  # (the run of 2026-12-24 at e6253b6), above the range: its val maps at a harder span
  perceptive-harder: {controller: perceptive, difficulty: [0.65, 1.0]}
  # with each foot's cone about the map normal (2026-12-25) the perceptive robot's val was
  # 77.6% traversable on [0.5, 1] and 74.0% on [0.65, 1]: one span harder still
  perceptive-hardest: {controller: perceptive, difficulty: [0.85, 1.0]}
  # how much of the exact map's gain survives an imperfect one: the perceptive robot on the
  # pipeline's span with i.i.d. height noise on every perceived cell (robot.perception.noise_m)
  perceptive-noise-1cm: {controller: perceptive, settings: [perception.noise_m=0.01]}
  perceptive-noise-2cm: {controller: perceptive, settings: [perception.noise_m=0.02]}
