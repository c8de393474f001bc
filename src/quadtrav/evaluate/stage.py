"""The ``evaluate`` stage: every classifier on the held-out test terrains.

    python -m quadtrav.evaluate [--params params.yaml] [key=value ...]

Classifiers: the geometric baseline (:mod:`quadtrav.evaluate.geometric`, its critical
values fitted on ``evaluate.geometric.fit_set`` only) and each trained model of
``evaluate.models`` (``data/models/<model>/best.ckpt``). On ``data/datasets/<test_set>.npz``
it writes, per classifier ``<name>``:

- ``reports/metrics/<name>.json`` (DVC metrics): accuracy, balanced accuracy, ROC-AUC,
  false-positive rate (blocked terrain called traversable), per-class precision, recall
  and F1, the confusion counts, a 95% interval of each headline figure from a bootstrap
  over test terrains, accuracy per terrain family, and ``provenance``: what the figures
  were made from (:func:`provenance`: the threshold, the test set and its sha256, and the
  checkpoint's sha256 and own record, or the fitted baseline's file and fit set);
- ``data/evaluation/confusion/<name>.csv``: one row per test patch, ``actual,predicted``
  (DVC's ``confusion`` plot template renders it with ``dvc plots show``);
- ``reports/evaluation/<name>_confusion.png``: counts and normalised rates;
- ``reports/per_terrain/<name>.json``: accuracy and error rates on each test terrain;

and ``reports/evaluation/per_family.png``, ``data/evaluation/geometric.json`` (the fitted
thresholds, for the ``maps`` stage) and ``data/evaluation/predictions.npz`` (every
classifier's P(traversable) per test patch). Test metrics and figures are logged to each
model's own MLflow run (the id in ``data/models/<model>/run.json``); the geometric
baseline gets a run ``evaluate-geometric``. Outputs are written once everything is
computed, each atomically.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from quadtrav import tracking
from quadtrav.atomic import write_bytes, write_csv, write_json
from quadtrav.config import load_params, run_stage, section
from quadtrav.dataset.config import DatasetConfig, PatchConfig
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.config import EvaluateConfig, evaluate_config
from quadtrav.evaluate.metrics import (
    bootstrap_intervals,
    classification_metrics,
    confusion,
    group_metrics,
)
from quadtrav.fingerprint import file_sha256
from quadtrav.npz import npz_bytes

DATA_DIR = Path("data/datasets")
MODELS_DIR = Path("data/models")
EVAL_DIR = Path("data/evaluation")
METRICS_DIR = Path("reports/metrics")
FIGURES_DIR = Path("reports/evaluation")
PER_TERRAIN_DIR = Path("reports/per_terrain")
GEOMETRIC = "geometric"
HEADLINE = ("accuracy", "balanced_accuracy", "auc", "fpr", "f1_traversable", "f1_blocked")
"""The figures that get a bootstrap interval."""


def load_set(path: Path) -> PatchSet:
    if not path.is_file():
        raise QuadtravError(path, "no such dataset file (run `dvc repro dataset`)")
    patch_set = PatchSet.load(path)
    if len(patch_set) == 0:
        raise QuadtravError(path, "dataset has no patches")
    return patch_set


def load_cnn(checkpoint: Path, name: str, patch: PatchConfig) -> Any:
    """A trained model as a classifier, checked against the dataset's patch geometry."""
    from quadtrav.evaluate.classifiers import CNNClassifier, check_geometry

    if not checkpoint.is_file():
        raise QuadtravError(checkpoint, f"no checkpoint (run `dvc repro train@{name}`)")
    classifier = CNNClassifier.from_checkpoint(checkpoint, name=name)
    check_geometry(classifier, patch, checkpoint)
    return classifier


def classifiers(cfg: EvaluateConfig, patch: PatchConfig, data_dir: Path, models_dir: Path,
                ) -> list[Any]:
    """The geometric baseline (fitted here, on the training set only) and every model."""
    from quadtrav.evaluate.geometric import fit_geometric

    fit_file = data_dir / f"{cfg.geometric.fit_set}.npz"
    fit_set = load_set(fit_file)
    print(f"evaluate: fitting the geometric baseline on {fit_file} ({len(fit_set)} patches)",
          flush=True)
    geometric = fit_geometric(fit_set.patches, fit_set.label,
                              spacing_m=patch.side_m / patch.size, name=GEOMETRIC)
    return [geometric, *(load_cnn(models_dir / model / "best.ckpt", model, patch)
                         for model in cfg.models)]


def evaluate(label: np.ndarray, prob: np.ndarray, test: PatchSet, cfg: EvaluateConfig,
             ) -> tuple[dict[str, Any], dict[str, dict[str, float | None]]]:
    """Every figure of one classifier's test predictions (see the module docstring), and
    the same per test terrain."""
    metrics = classification_metrics(label, prob, cfg.threshold)
    counts = confusion(label, (prob >= cfg.threshold).astype(np.int64))
    intervals = bootstrap_intervals(label, prob, test.terrain, cfg.bootstrap.resamples,
                                    cfg.bootstrap.level, cfg.bootstrap.seed, cfg.threshold)
    families = list(test.meta["families"])
    terrains = list(test.meta["terrains"])
    return {
        **{key: _round(value) for key, value in metrics.items()},
        "confusion": {"tn": int(counts[0, 0]), "fp": int(counts[0, 1]),
                      "fn": int(counts[1, 0]), "tp": int(counts[1, 1])},
        "ci95": {key: {"low": _round(intervals[key][0]), "high": _round(intervals[key][1])}
                 for key in HEADLINE},
        "per_family": _rounded(group_metrics(label, prob, test.family, families,
                                             cfg.threshold)),
    }, _rounded(group_metrics(label, prob, test.terrain, terrains, cfg.threshold))


def _round(value: float) -> float | None:
    value = float(value)
    return None if not np.isfinite(value) else round(value, 6)


def _rounded(groups: dict[str, dict[str, float]]) -> dict[str, dict[str, float | None]]:
    return {name: {key: _round(v) for key, v in row.items()} for name, row in groups.items()}


def provenance(cfg: EvaluateConfig, test_sha: str, made_from: dict[str, Any]) -> dict[str, Any]:
    """What one classifier's figures were made from: the decision threshold, the test set
    and its file's sha256, and ``made_from`` (:func:`checkpoint_record` or
    :func:`geometric_record`). ``compare`` refuses to set figures side by side whose
    provenance differs."""
    return {"threshold": cfg.threshold, "test_set": cfg.test_set, "test_sha256": test_sha,
            **made_from}


def checkpoint_record(checkpoint: Path) -> dict[str, Any]:
    """A trained model's checkpoint: its sha256 and its own ``info`` (model, optimizer,
    seed, training set, best epoch) and ``architecture`` (filters, ...); never weights."""
    from quadtrav.train.checkpoint import read_checkpoint

    payload = read_checkpoint(checkpoint)
    return {"checkpoint": checkpoint.as_posix(), "checkpoint_sha256": file_sha256(checkpoint),
            "info": _plain(payload["info"]), "architecture": _plain(payload["architecture"])}


def geometric_record(fitted: Path, fit_file: Path, fit_set: str) -> dict[str, Any]:
    """The fitted geometric baseline: its file's sha256 and the set it was fitted on."""
    return {"classifier_file": fitted.as_posix(), "classifier_sha256": file_sha256(fitted),
            "fit_set": fit_set, "fit_sha256": file_sha256(fit_file)}


def _plain(value: Any) -> Any:
    """``value`` as JSON: dicts, lists and scalars (numpy or torch scalars as Python's)."""
    if isinstance(value, dict):
        return {str(key): _plain(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(item) for item in value]
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if hasattr(value, "item") and getattr(value, "ndim", 0) == 0:
        return value.item()
    return str(value)


def write_confusion_csv(path: Path, label: np.ndarray, pred: np.ndarray) -> None:
    """``actual,predicted`` per sample, classes by name (DVC's confusion template)."""
    from quadtrav.evaluate.figures import CLASS_NAMES

    write_csv(path, ("actual", "predicted"),
              ((CLASS_NAMES[a], CLASS_NAMES[p]) for a, p in zip(label, pred, strict=True)))


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        data_dir: Path = DATA_DIR, models_dir: Path = MODELS_DIR, eval_dir: Path = EVAL_DIR,
        metrics_dir: Path = METRICS_DIR, figures_dir: Path = FIGURES_DIR,
        per_terrain_dir: Path = PER_TERRAIN_DIR) -> dict[str, dict[str, Any]]:
    began = time.time()  # the stage's start, and its MLflow run's
    loaded = load_params(params, list(overrides or []))
    cfg = evaluate_config(loaded, params)
    patch = section(loaded, "dataset", DatasetConfig, params).patch
    test_file = data_dir / f"{cfg.test_set}.npz"
    test = load_set(test_file)
    test_sha = file_sha256(test_file)
    found = classifiers(cfg, patch, data_dir, models_dir)
    made_from = {model: checkpoint_record(models_dir / model / "best.ckpt")
                 for model in cfg.models}
    label = test.label.astype(np.int64)

    results: dict[str, dict[str, Any]] = {}
    per_terrain: dict[str, dict[str, Any]] = {}
    probs: dict[str, np.ndarray] = {}
    for classifier in found:
        print(f"evaluate: {classifier.name} on {test_file} ({len(test)} patches)", flush=True)
        probs[classifier.name] = np.asarray(classifier.predict(test.patches), np.float32)
        results[classifier.name], per_terrain[classifier.name] = evaluate(
            label, probs[classifier.name], test, cfg)
        row = results[classifier.name]
        print(f"evaluate: {classifier.name}: accuracy {row['accuracy']:.4f} "
              f"[{row['ci95']['accuracy']['low']:.4f}, {row['ci95']['accuracy']['high']:.4f}]"
              f", balanced {row['balanced_accuracy']:.4f}, AUC {row['auc']:.4f}, "
              f"FPR {row['fpr']:.4f}", flush=True)

    from quadtrav.evaluate.figures import confusion_figure, family_figure
    from quadtrav.figures import save_png

    geometric = found[0]
    write_json(eval_dir / "geometric.json", geometric.to_dict())
    made_from[GEOMETRIC] = geometric_record(eval_dir / "geometric.json",
                                            data_dir / f"{cfg.geometric.fit_set}.npz",
                                            cfg.geometric.fit_set)
    for name, row in results.items():
        row["provenance"] = provenance(cfg, test_sha, made_from[name])
    write_bytes(eval_dir / "predictions.npz", npz_bytes(
        {"label": test.label, "terrain": test.terrain, "family": test.family,
         **{f"prob_{name}": prob for name, prob in probs.items()}},
        meta={"set": cfg.test_set, "classifiers": list(probs)}))
    for name, row in results.items():
        pred = (probs[name] >= cfg.threshold).astype(np.int64)
        write_confusion_csv(eval_dir / "confusion" / f"{name}.csv", label, pred)
        counts = confusion(label, pred)
        save_png(confusion_figure(counts, f"{name} on the {cfg.test_set} terrains: accuracy "
                                          f"{row['accuracy']:.1%}, FPR {row['fpr']:.1%}"),
                 figures_dir / f"{name}_confusion.png")
        write_json(per_terrain_dir / f"{name}.json", per_terrain[name])
        write_json(metrics_dir / f"{name}.json", row)
    save_png(family_figure({name: row["per_family"] for name, row in results.items()}),
             figures_dir / "per_family.png")
    log_to_mlflow(results, cfg, models_dir, metrics_dir, figures_dir, per_terrain_dir, began,
                  geometric.to_dict())
    return results


def log_to_mlflow(results: dict[str, dict[str, Any]], cfg: EvaluateConfig, models_dir: Path,
                  metrics_dir: Path, figures_dir: Path, per_terrain_dir: Path, began: float,
                  geometric: dict[str, Any]) -> None:
    """Test figures into each model's training run (``test_*`` metrics, the figures as
    artifacts); the geometric baseline into a run of its own, the stage's run: it starts at
    ``began``, the stage's start (``time.time()``)."""
    import mlflow

    for name, row in results.items():
        if name == GEOMETRIC:
            opened = tracking.start_run("evaluate", run_name="evaluate-geometric",
                                        params={f"geometric.{k}": v
                                                for k, v in geometric.items()},
                                        tags={"model": GEOMETRIC, "test_set": cfg.test_set},
                                        started=began)
        else:
            opened = tracking.resume_run(models_dir / name / "run.json")
        with opened as mlflow_run:
            if mlflow_run is None:
                print(f"evaluate: {name}: its training run is not in this MLflow store; "
                      "test metrics are in the reports only", flush=True)
                continue
            flat = {f"test_{key}": row[key] for key in HEADLINE + ("fnr",)
                    if row[key] is not None}
            for key in HEADLINE:
                for end in ("low", "high"):
                    if row["ci95"][key][end] is not None:
                        flat[f"test_{key}_ci95_{end}"] = row["ci95"][key][end]
            mlflow.log_metrics(flat)
            mlflow.set_tag("test_set", cfg.test_set)
            for artifact, folder in ((metrics_dir / f"{name}.json", "evaluation"),
                                     (per_terrain_dir / f"{name}.json", "evaluation/per_terrain"),
                                     (figures_dir / f"{name}_confusion.png", "evaluation"),
                                     (figures_dir / "per_family.png", "evaluation")):
                mlflow.log_artifact(str(artifact), folder)


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.evaluate", __doc__, "evaluate.threshold=0.6", run, argv)
