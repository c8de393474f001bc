# The robots compared on val (`dvc repro profiles/robot_compare/dvc.yaml`,
# reports/robot_compare/): each controller of robot.perception walks the same terrains of
# `set` under the same rollouts settings, its walks labeled by the dataset stage's rule,
# and the default robot is chosen on that set (never test) by the label rules' own
# criterion: of the robots whose natural traversable share lies in
# dataset.rules.traversable_range, the one with the lower single-walk pair disagreement d.
set: val
controllers: [blind, perceptive]
