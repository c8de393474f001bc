# quadtrav configuration. Hydra composes this file and its groups into params.yaml:
#   quadtrav params                      # after editing anything under conf/
#   dvc exp run -S terrain.size_m=8      # DVC recomposes with overrides, then runs
# Every stage reads its own section of params.yaml.
defaults:
  - terrain: default
  - robot: anymal_like
  - rollouts: default
  - dataset: default
  - model@models.baseline: baseline
  - model@models.improved: improved
  - train: default
  - optimizer@optimizers.adam: adam          # every optimizer config by name, for the
  - optimizer@optimizers.adadelta: adadelta  # ablation's optimizer swaps
  - optimizer@optimizers.sgd: sgd
  - ablation: default
  - evaluate: default
  - dwa: default
  - navigate: default
  - _self_
