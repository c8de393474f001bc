# Jobs side by side on this machine (hydra-joblib-launcher):
#   python -m quadtrav.train -m hydra/launcher=parallel optimizer=adam,adadelta,sgd
# Two at a time, each with experiment.num_threads (1) torch threads: two CPU cores busy.
# More cores: hydra.launcher.n_jobs=N (and experiment.num_threads to taste).
defaults:
  - joblib
  - _self_

n_jobs: 2
backend: loky        # separate processes: torch and MuJoCo state are per process
prefer: processes
