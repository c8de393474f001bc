# The approach probe (`dvc repro ceiling`): the label ceiling measured where the samples
# are. For each set, a seeded sample of its labeled poses (x, y, heading), stratified by
# family, each walked `repeats` times from `approach_m` behind along its heading (seeded
# start jitter and gait phase as in the rollouts, commanded as in the rollouts) and each
# walk labeled by the dataset's own rule where it reaches the pose (dataset.same_patch).
# reports/ceiling.json: per set and family the Bayes ceiling E[max(p, 1 - p)], d and the
# share of walks that reached their pose; every classifier's expected accuracy there.
# About 7 minutes a set on 2 cores.
sets: [test, val]
poses: 400           # per set, split evenly over its families
repeats: 8
approach_m: 1.5
max_duration_s: 10.0 # a walk that has not reached its pose by then is stopped (not reached)
bootstrap: 200       # resamples of the poses for each interval
seed: 0
workers: 0           # processes; 0 = one per core
