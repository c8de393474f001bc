"""The ``experiment`` stage: train the experiment's model and score it on the test set.

    python -m quadtrav.experiment [--params params.yaml] [key=value ...]
    dvc exp run -S model=baseline -S optimizer=adam        # one experiment
    dvc exp run --queue -S 'model=baseline,improved' -S 'optimizer=adam,adadelta'
    dvc queue start -j 2 && dvc exp show                   # a grid of four

Trains the top-level ``model`` with the top-level ``optimizer`` under ``experiment``'s
budget (:mod:`quadtrav.experiment.run`); group overrides such as ``optimizer=sgd``
compose ``conf/`` instead of reading params.yaml, as ``dvc exp run -S`` does. Writes
``data/experiment/best.ckpt`` and ``run.json``, ``reports/experiment.json`` (DVC metrics:
validation and ``test_*`` figures) and ``reports/experiment_curves.csv`` (a DVC plot).
An experiment that an ablation cell's seed already trained (``data/ablation/``: at the
default config, ``improved-train60-adam`` seed 0) is taken from there, not trained again.
Queued experiments run in temporary copies of the repo and still log to the workspace's
MLflow store (:func:`quadtrav.paths.workspace_root`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from quadtrav.ablation.stage import OUT_DIR as ABLATION_DIR
from quadtrav.config import load_config, run_stage
from quadtrav.experiment.run import run_experiment

NAME = "experiment"


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        models_dir: Path = Path("data"), reports_dir: Path = Path("reports"),
        data_dir: Path | None = None, ablation_dir: Path = ABLATION_DIR) -> dict[str, Any]:
    cfg, source = load_config(params, list(overrides or []))
    where = params if source == str(params) else "conf"
    return run_experiment(cfg, where, source, name=NAME, models_dir=models_dir,
                          reports_dir=reports_dir, data_dir=data_dir,
                          ablation_dir=ablation_dir)


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.experiment", __doc__, "experiment.seed=1", run, argv)
