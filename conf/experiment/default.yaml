# The experiment workflow's budget: what `dvc exp run -S model=... -S optimizer=...` and each
# job of a Hydra sweep train under. The ablation grid's budget (conf/ablation/), so results
# line up with its cells: 200k samples in two epochs of 100k fresh patches (~4 min for the
# improved CNN on 2 CPU cores, ~1 min for the baseline). Everything else is `train`.
seed: 0
max_samples: 200000
epoch_samples: 100000
patience: 2
num_threads: 1        # torch threads per run: `dvc queue start -j 2` / joblib n_jobs 2 on 2 cores
eval_set: test        # scored once the model is chosen on `train.val_set`; never selects
