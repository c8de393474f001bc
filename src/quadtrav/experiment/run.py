"""Train one experiment's model and score it: what a ``dvc exp`` run and each job of a
Hydra sweep do.

The model is the top-level ``model`` of the config, trained with the top-level
``optimizer`` (``dvc exp run -S model=baseline -S optimizer=adam``, or ``model.filters=...``
in a sweep), under the budget of ``experiment`` (the ablation grid's, so every experiment
compares with its cells), everything else as ``train`` has it. It is chosen on
``train.val_set`` as every model is, then scored once on ``experiment.eval_set``.

One MLflow run per experiment, tagged like every training run (model, optimizer, seed,
train_set, dataset_hash, git commit; ``dvc_experiment`` inside ``dvc exp run``) plus
``experiment`` and ``filters``, holding the test figures as ``test_*`` metrics.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from quadtrav import tracking
from quadtrav.atomic import write_json
from quadtrav.experiment.config import MODEL_KEY, training_config
from quadtrav.train.config import model_config

TEST_KEYS = ("accuracy", "balanced_accuracy", "auc", "fpr", "fnr")


def model_label(cfg: DictConfig, where: str | Path = "params.yaml") -> str:
    """``baseline`` or ``improved`` when the experiment's architecture and training set are
    those of ``models.<name>``, else ``cnn`` and its filters, e.g. ``cnn16-32-64``."""
    ours = _identity(cfg.model)
    for name in cfg.get("models", {}):
        if _identity(cfg.models[name]) == ours:
            return str(name)
    return "cnn" + "-".join(str(f) for f in cfg.model.filters)


def _identity(model: DictConfig) -> dict[str, Any]:
    fields = OmegaConf.to_container(model, resolve=True)
    fields.pop("optimizer", None)
    return fields


def run_experiment(cfg: DictConfig, where: str | Path, source: str, *, name: str,
                   models_dir: Path, reports_dir: Path, run_label: str | None = None,
                   tags: dict[str, str] | None = None,
                   mlflow_experiment: str = tracking.DEFAULT_EXPERIMENT,
                   data_dir: Path | None = None) -> dict[str, Any]:
    """Train and score the experiment; return (and write to ``<reports_dir>/<name>.json``)
    the training metrics and the ``test_*`` figures.

    Writes what :func:`quadtrav.train.stage.train_model` writes under ``name``: the
    checkpoint ``<models_dir>/<name>/best.ckpt`` with ``run.json``, and the curves
    ``<reports_dir>/<name>_curves.csv``.
    """
    from quadtrav.evaluate.config import evaluate_config
    from quadtrav.train.stage import DATA_DIR, train_model

    data_dir = data_dir or DATA_DIR
    training, experiment = training_config(cfg, where)
    model = model_config(training, MODEL_KEY, where)
    threshold = evaluate_config(cfg, where).threshold
    label = model_label(cfg, where)
    eval_file = data_dir / f"{experiment.eval_set}.npz"
    from quadtrav.evaluate.stage import load_set

    eval_set = load_set(eval_file)  # fails now, not after training, when it is missing
    all_tags = {"model": label, "experiment": "1",
                "filters": "-".join(str(f) for f in model.filters), **(tags or {})}
    metrics = train_model(
        training, MODEL_KEY, where, source, name=name, data_dir=data_dir,
        run_label=run_label or f"experiment-{label}-{model.optimizer.name}-s{experiment.seed}",
        extra_tags=all_tags, models_dir=models_dir, reports_dir=reports_dir,
        experiment=mlflow_experiment)

    from quadtrav.evaluate.classifiers import CNNClassifier
    from quadtrav.evaluate.metrics import classification_metrics

    checkpoint = models_dir / name / "best.ckpt"
    print(f"experiment: scoring {checkpoint} on {eval_file} ({len(eval_set)} patches)",
          flush=True)
    prob = CNNClassifier.from_checkpoint(checkpoint).predict(eval_set.patches)
    scored = classification_metrics(eval_set.label.astype(np.int64), prob, threshold)
    test = {f"test_{key}": round(float(scored[key]), 6) for key in TEST_KEYS
            if np.isfinite(scored[key])}
    result = {"model": label, "optimizer": model.optimizer.name, "seed": experiment.seed,
              "train_set": model.train_set, "eval_set": experiment.eval_set,
              **test, **metrics}
    with tracking.resume_run(models_dir / name / "run.json") as mlflow_run:
        if mlflow_run is not None:
            import mlflow

            mlflow.log_metrics(test)
            mlflow.set_tag("test_set", experiment.eval_set)
    write_json(reports_dir / f"{name}.json", result)
    print(f"experiment: {label} with {model.optimizer.name}: val acc "
          f"{metrics['best_val_acc']:.4f}, {experiment.eval_set} acc "
          f"{test.get('test_accuracy', float('nan')):.4f}", flush=True)
    return result
