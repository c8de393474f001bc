# @package _global_
# Optuna (TPE) over the learning rate and the dropout of the experiment's model:
#   python -m quadtrav.train -m +tune=lr_dropout                     # 12 trials
#   python -m quadtrav.train -m +tune=lr_dropout model=baseline optimizer=adadelta \
#       hydra.sweeper.n_trials=30
# Each trial is a job like any sweep's (its MLflow run, its row in reports/sweeps/); it
# returns its best validation accuracy, which Optuna maximises: the test set never steers.
defaults:
  - override /hydra/sweeper: optuna

hydra:
  sweeper:
    direction: maximize
    study_name: lr_dropout
    storage: null      # in memory; sqlite:///optuna.db keeps the study across sweeps
    n_trials: 12
    n_jobs: 1          # trials asked at a time (with hydra/launcher=parallel, set 2)
    sampler:
      seed: 0
    params:
      optimizer.lr: tag(log, interval(0.0001, 0.01))
      model.dropout: interval(0.0, 0.7)
