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

No model is trained twice: when an ablation cell's seed was trained from exactly what the
experiment would train from (:func:`ablation_seed_for`), the ``experiment`` stage takes
its checkpoint, metrics and curves instead of training again (its run is tagged
``reused_from``), and scores it. At the default config that is ``improved-train60-adam``'s
seed 0.
"""

from __future__ import annotations

import json
import time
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


NOT_RESULTS = ("num_threads", "progress_bar")
"""``train`` settings that change how fast a run trains or what it shows, not what it
learns (torch's CPU threads may reorder float sums, so weights agree to rounding, not bit
for bit; the ablation's side-by-side seeds draw no progress bar)."""


def ablation_seed_for(training: DictConfig, data_dir: Path, ablation_dir: Path
                      ) -> tuple[str, Path] | None:
    """The ablation seed (its cell's name and ``s<seed>`` path stem) that was trained from
    what ``training`` (:func:`~quadtrav.experiment.config.training_config`) trains from:
    the same model section and trainer settings (but :data:`NOT_RESULTS`), training and
    validation files and trainer code, as its ``s<seed>.config.json`` records; None if
    no seed was, or its checkpoint or metrics are missing."""
    from quadtrav.ablation.stage import fingerprint

    def comparable(record: dict[str, Any]) -> dict[str, Any]:
        train = {k: v for k, v in record.get("train", {}).items() if k not in NOT_RESULTS}
        return {**record, "train": train}

    wanted = comparable(fingerprint(training, MODEL_KEY, data_dir))
    for config_file in sorted(ablation_dir.glob("*/s*.config.json")):
        stem = config_file.with_name(config_file.name.removesuffix(".config.json"))
        if not ((stem / "best.ckpt").is_file() and stem.with_suffix(".json").is_file()):
            continue
        try:
            recorded = json.loads(config_file.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(recorded, dict) and comparable(recorded) == wanted:
            return config_file.parent.name, stem
    return None


def reuse_ablation_seed(training: DictConfig, where: str | Path, cell: str, stem: Path, *,
                        name: str, models_dir: Path, reports_dir: Path, run_label: str,
                        tags: dict[str, str], mlflow_experiment: str,
                        started: float | None = None) -> dict[str, Any]:
    """What :func:`quadtrav.train.stage.train_model` would write under ``name``, taken from
    the ablation seed at ``stem`` (``data/ablation/<cell>/s<seed>``), in an MLflow run of its
    own (begun at ``started``, ``time.time()``) that names the seed's run; returns the
    seed's training metrics."""
    from quadtrav.atomic import copy_file
    from quadtrav.config import flatten

    out = models_dir / name
    for source, target in ((stem / "best.ckpt", out / "best.ckpt"),
                           (stem.with_name(f"{stem.name}_curves.csv"),
                            reports_dir / f"{name}_curves.csv")):
        copy_file(source, target)
    metrics = json.loads(stem.with_suffix(".json").read_text())
    try:
        seed_run = json.loads((stem / "run.json").read_text())["run_id"]
    except (OSError, ValueError, KeyError):
        seed_run = "unknown"
    resolved = OmegaConf.to_container(training, resolve=True)
    assert isinstance(resolved, dict)
    model = model_config(training, MODEL_KEY, where)
    all_tags = {"model": tags.get("model", MODEL_KEY), "optimizer": model.optimizer.name,
                "seed": str(training.train.seed), "train_set": model.train_set,
                "val_set": str(training.train.val_set),
                "reused_from": f"ablation {cell} {stem.name}", "reused_run_id": seed_run,
                **tags}
    with tracking.start_run("train", run_name=run_label, params=flatten(resolved),
                            tags=all_tags, experiment=mlflow_experiment,
                            started=started) as mlflow_run:
        import mlflow

        mlflow.log_metrics({key: float(value) for key, value in metrics.items()
                            if isinstance(value, (int, float))})
    write_json(out / "run.json", {"run_id": mlflow_run.info.run_id})
    write_json(reports_dir / f"{name}.json", metrics)
    print(f"experiment: trained before as ablation {cell} {stem.name} ({stem}): reused, "
          f"best val acc {metrics['best_val_acc']:.4f}", flush=True)
    return metrics


def run_experiment(cfg: DictConfig, where: str | Path, source: str, *, name: str,
                   models_dir: Path, reports_dir: Path, run_label: str | None = None,
                   tags: dict[str, str] | None = None,
                   mlflow_experiment: str = tracking.DEFAULT_EXPERIMENT,
                   data_dir: Path | None = None,
                   ablation_dir: Path | None = None) -> dict[str, Any]:
    """Train and score the experiment; return (and write to ``<reports_dir>/<name>.json``)
    the training metrics and the ``test_*`` figures.

    Writes what :func:`quadtrav.train.stage.train_model` writes under ``name``: the
    checkpoint ``<models_dir>/<name>/best.ckpt`` with ``run.json``, and the curves
    ``<reports_dir>/<name>_curves.csv``. With ``ablation_dir`` (the ``experiment`` stage's
    ``data/ablation``), a seed trained there from the same config is reused instead
    (:func:`ablation_seed_for`).
    """
    from quadtrav.evaluate.config import evaluate_config
    from quadtrav.train.stage import DATA_DIR, train_model

    began = time.time()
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
    run_label = run_label or f"experiment-{label}-{model.optimizer.name}-s{experiment.seed}"
    trained = ablation_seed_for(training, data_dir, ablation_dir) if ablation_dir else None
    if trained is not None:
        metrics = reuse_ablation_seed(training, where, *trained, name=name,
                                      models_dir=models_dir, reports_dir=reports_dir,
                                      run_label=run_label, tags=all_tags,
                                      mlflow_experiment=mlflow_experiment, started=began)
    else:
        metrics = train_model(
            training, MODEL_KEY, where, source, name=name, data_dir=data_dir,
            run_label=run_label, extra_tags=all_tags, models_dir=models_dir,
            reports_dir=reports_dir, experiment=mlflow_experiment)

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
    # scoring is this stage's work too: the run's duration covers it
    with tracking.resume_run(models_dir / name / "run.json", extend=True) as mlflow_run:
        if mlflow_run is not None:
            import mlflow

            mlflow.log_metrics(test)
            mlflow.set_tag("test_set", experiment.eval_set)
    write_json(reports_dir / f"{name}.json", result)
    print(f"experiment: {label} with {model.optimizer.name}: val acc "
          f"{metrics['best_val_acc']:.4f}, {experiment.eval_set} acc "
          f"{test.get('test_accuracy', float('nan')):.4f}", flush=True)
    return result
