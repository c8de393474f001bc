# Each job of a sweep as a SLURM job (hydra-submitit-launcher), for users on a cluster:
#   python -m quadtrav.train -m hydra/launcher=slurm hydra.launcher.partition=gpu \
#       model.filters='[16,32,64]','[32,64,128]' optimizer=adam,sgd
# Jobs must see this checkout and its data/datasets/ (a shared file system), and the MLflow
# store: point MLFLOW_TRACKING_URI at an `mlflow server` (a SQLite file on NFS locks badly).
# submitit writes each job's logs to multirun/<sweep>/.submitit/<job id>/.
defaults:
  - submitit_slurm
  - _self_

partition: null      # your cluster's partition (hydra.launcher.partition=...)
timeout_min: 60      # the experiment budget takes ~4 min on 2 CPU cores, far less on a GPU
nodes: 1
tasks_per_node: 1
cpus_per_task: 4
gpus_per_node: 1     # train.accelerator=auto uses it; 0 for CPU-only partitions
mem_gb: 16           # train60 is ~350k float16 patches (~0.7 GB) plus the model
array_parallelism: 16
