"""The experiment workflow's Hydra app: ``python -m quadtrav.train`` without ``--model``.

    python -m quadtrav.train model=baseline optimizer=sgd            # one run, in outputs/
    python -m quadtrav.train -m model.filters='[5,5,5]','[16,32,64]','[32,64,128]' \\
        optimizer=adam,adadelta,sgd                                  # a sweep of nine
    python -m quadtrav.train -m hydra/launcher=parallel ...          # two jobs at a time
    python -m quadtrav.train -m hydra/launcher=slurm ...             # on a SLURM cluster
    python -m quadtrav.train -m +tune=lr_dropout                     # Optuna: lr, dropout

It composes ``conf/`` with the overrides (Hydra's override grammar; params.yaml is not
read) and, for each job, trains and scores the experiment's model as the ``experiment``
stage does (:func:`quadtrav.experiment.run.run_experiment`) on the datasets the pipeline
produced (``data/datasets/``). Each job writes its checkpoint, curves and ``model.json``
in its Hydra output folder, ``multirun/<sweep>/<job>/``, and is one MLflow run in the
MLflow experiment ``sweep-<sweep>`` (tags ``sweep``, ``sweep_job``, ``overrides``), so the
UI's compare view lines the sweep up; at the end the sweep's table is written to
``reports/sweeps/<sweep>.{md,csv,png}`` (:mod:`quadtrav.experiment.sweep`). A job returns
its best validation accuracy, the objective the Optuna sweeper maximises: the test set
never steers a sweep.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from quadtrav.config import CONF_DIR, CONF_NAME
from quadtrav.errors import QuadtravError, fail
from quadtrav.paths import project_root

NAME = "model"
"""Each job's outputs: ``<job dir>/model/best.ckpt``, ``model.json``, ``model_curves.csv``."""


def job(cfg: DictConfig) -> float:
    """One job of a run or a sweep; returns the best validation accuracy."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from quadtrav import tracking
    from quadtrav.experiment.run import run_experiment

    hydra_cfg = HydraConfig.get()
    out_dir = Path(hydra_cfg.runtime.output_dir)
    overrides = " ".join(hydra_cfg.overrides.task)
    tags = {"overrides": overrides or "(none)"}
    mlflow_experiment = tracking.DEFAULT_EXPERIMENT
    run_label = None
    if hydra_cfg.mode == RunMode.MULTIRUN:
        sweep = Path(str(hydra_cfg.sweep.dir)).name
        tags.update({"sweep": sweep, "sweep_job": str(hydra_cfg.job.num)})
        mlflow_experiment = f"sweep-{sweep}"
        run_label = f"sweep-{sweep}-{hydra_cfg.job.num}"
    where = project_root() / CONF_DIR
    try:
        result = run_experiment(cfg, where, f"{where} (composed: {overrides or 'defaults'})",
                                name=NAME, models_dir=out_dir, reports_dir=out_dir,
                                run_label=run_label, tags=tags,
                                mlflow_experiment=mlflow_experiment)
    except QuadtravError as error:
        fail(error)
    return float(result["best_val_acc"])


def main() -> None:
    import hydra

    from quadtrav import tracking

    tracking.open_store()  # before a parallel launcher's workers would race to create it
    conf_dir = project_root() / CONF_DIR
    hydra.main(version_base="1.3", config_path=str(conf_dir), config_name=CONF_NAME)(job)()
