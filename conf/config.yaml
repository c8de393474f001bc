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
  - study: default
  - protocols: default
  - protocols@protocols_long: long   # the long curves' profile (profiles/protocols_long/)
  - evaluate: default
  - calibration: default
  - ceiling: default
  - robot_compare: default   # the robots on val (profiles/robot_compare/)
  - arrival: default
  - dwa: default
  - navigate: default
  # The experiment workflow (`experiment` stage, `dvc exp run -S model=... -S optimizer=...`,
  # and Hydra sweeps `python -m quadtrav.train -m ...`): one architecture from conf/model/
  # trained with one optimizer, under the budget of conf/experiment/.
  - model: improved
  - optimizer: adam
  - experiment: default
  - override hydra/launcher: basic   # sequential, in this process; see conf/hydra/launcher/
  - override hydra/job_logging: none # Lightning and the stages print their own progress
  - _self_

# the experiment's model trains with the top-level `optimizer`, whatever its own file names
model:
  optimizer: ${optimizer}

# Hydra's own settings, for the Hydra app `python -m quadtrav.train [-m] ...` only
# (params.yaml never holds them). Each job of a sweep writes its checkpoint, curves and
# result.json in multirun/<sweep>/<job>; the sweep's table goes to reports/sweeps/<sweep>.
hydra:
  run:
    dir: outputs/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  help:
    app_name: python -m quadtrav.train
    header: |-
      ${hydra.help.app_name}: train and score the experiment's model (the top-level model
      with the top-level optimizer, under the experiment budget) on data/datasets/, for one
      run or, with -m, a sweep (docs/experiments.md). With --model NAME it is instead the
      pipeline's train stage, which reads params.yaml (--model NAME --help).
    footer: |-
      Examples:
        ${hydra.help.app_name} -m model.filters='[16,32,64]','[32,64,128]' optimizer=adam,sgd
        ${hydra.help.app_name} -m hydra/launcher=parallel optimizer=adam,adadelta
        ${hydra.help.app_name} -m +tune=lr_dropout
  callbacks:
    sweep_summary:
      _target_: quadtrav.experiment.sweep.SweepSummary
      reports_dir: reports/sweeps
