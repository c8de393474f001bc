# The calibrate stage (python -m quadtrav.evaluate.calibrate): each classifier's score
# mapped to calibrated P(traversable) by isotonic regression, fitted here and measured on
# the evaluate stage's test predictions. The navigate stage plans on calibrated P.
set: val     # fitted on this dataset only (never the test set)
bins: 15     # equal-width bins of the reliability diagrams and the expected calibration error
