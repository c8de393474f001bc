"""The ``calibrate`` stage: every classifier's P(traversable) calibrated on ``val``.

    python -m quadtrav.evaluate.calibrate [--params params.yaml] [key=value ...]

For the geometric baseline (``data/evaluation/geometric.json``) and each model of
``evaluate.models`` (``data/models/<model>/best.ckpt``), it scores the patches of
``data/datasets/<calibration.set>.npz``, fits an isotonic calibration to their labels
(:mod:`quadtrav.evaluate.calibration`) and measures it on the test patches the
``evaluate`` stage scored (``data/evaluation/predictions.npz``): never fitted on test.

Writes ``data/calibration/calibration.json`` (each classifier's breakpoints, what the
``navigate`` stage applies to its maps, so that one ``dwa.reject_below`` means the same
chance of success for every source), ``reports/calibration.json`` (DVC metrics: the
expected calibration error of each classifier on val, raw, and on test, raw and
calibrated (on val itself a calibration is near 0 by construction, so it is not reported), and
the test accuracy at 0.5 after calibration beside the raw one) and
``reports/calibration/reliability.png`` (reliability diagrams on test, raw and
calibrated), and logs the figures to an MLflow run ``calibrate``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadtrav import tracking
from quadtrav.atomic import write_json
from quadtrav.config import flatten, load_params, run_stage, section
from quadtrav.dataset.config import DatasetConfig
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.calibration import (
    CALIBRATION_FILE,
    Calibration,
    Reliability,
    fit,
    reliability,
)
from quadtrav.evaluate.classifiers import classifier_files, load_classifier
from quadtrav.evaluate.config import evaluate_config
from quadtrav.evaluate.stage import DATA_DIR, EVAL_DIR, MODELS_DIR, load_set
from quadtrav.fingerprint import file_sha256

SUMMARY_FILE = Path("reports/calibration.json")
FIGURE_FILE = Path("reports/calibration/reliability.png")


@dataclass
class CalibrationConfig:
    """The ``calibration`` section (``conf/calibration/default.yaml``)."""

    set: str
    """The dataset the calibrations are fitted on (never the test set)."""
    bins: int
    """Equal-width bins of the reliability diagrams and the ECE."""


def calibration_config(cfg, where: str | Path = "params.yaml") -> CalibrationConfig:
    """Validate the ``calibration`` section; faults are one error naming the key."""
    calibration = section(cfg, "calibration", CalibrationConfig, where)
    test_set = cfg.get("evaluate", {}).get("test_set")
    if calibration.set == test_set:
        raise QuadtravError(f"{where}: calibration.set", f"must not be the test set "
                                                         f"'{test_set}'")
    if calibration.bins < 2:
        raise QuadtravError(f"{where}: calibration.bins", "must be at least 2")
    return calibration


def reliability_figure(raw: dict[str, Reliability], calibrated: dict[str, Reliability],
                       test_set: str):
    """Fraction traversable against mean P per bin, test set: raw (left), calibrated
    (right), a line per classifier, the diagonal for perfect calibration."""
    from quadtrav.figures import plt

    fig, axes = plt.subplots(1, 2, figsize=(9.5, 4.4), layout="constrained", sharey=True)
    for ax, bins, title in ((axes[0], raw, "raw score"), (axes[1], calibrated, "calibrated")):
        ax.plot([0, 1], [0, 1], color="grey", lw=1, ls="--", label="perfect")
        for name, rel in bins.items():
            filled = rel.count > 0
            ax.plot(rel.mean_p[filled], rel.fraction[filled], marker="o", ms=3,
                    label=f"{name} (ECE {rel.ece:.3f})")
        ax.set(xlim=(0, 1), ylim=(0, 1), xlabel="mean P(traversable) in bin",
               title=f"{title}, {test_set} patches")
        ax.legend(fontsize=8, loc="upper left")
    axes[0].set_ylabel("fraction traversable")
    fig.suptitle("Reliability: calibrated on val, measured on test")
    return fig


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        data_dir: Path = DATA_DIR, models_dir: Path = MODELS_DIR, eval_dir: Path = EVAL_DIR,
        calibration_file: Path = CALIBRATION_FILE, summary_file: Path = SUMMARY_FILE,
        figure_file: Path = FIGURE_FILE) -> dict[str, Any]:
    """Fit every calibration, write the outputs, return the summary."""
    began = time.time()  # the stage's start, and its MLflow run's
    from quadtrav.figures import save_png

    loaded = load_params(params, list(overrides or []))
    evaluate = evaluate_config(loaded, params)
    cfg = calibration_config(loaded, params)
    patch = section(loaded, "dataset", DatasetConfig, params).patch
    fit_file = data_dir / f"{cfg.set}.npz"
    fit_set = load_set(fit_file)
    files = classifier_files(list(evaluate.models), models_dir, eval_dir)
    predictions = _predictions(eval_dir / "predictions.npz", evaluate.test_set, list(files))
    calibrations: dict[str, Calibration] = {}
    summary: dict[str, Any] = {"set": cfg.set, "test_set": evaluate.test_set,
                               "bins": cfg.bins, "classifiers": {}}
    raw_bins: dict[str, Reliability] = {}
    calibrated_bins: dict[str, Reliability] = {}
    test_label = predictions["label"].astype(np.int64)
    for name, path in files.items():
        print(f"calibrate: {name} on {fit_file} ({len(fit_set)} patches)", flush=True)
        score = np.asarray(load_classifier(name, path, patch).predict(fit_set.patches))
        calibration = fit(score, fit_set.label)
        calibrations[name] = calibration
        test_score = np.asarray(predictions[f"prob_{name}"], np.float64)
        test_p = calibration.apply(test_score)
        raw_bins[name] = reliability(test_score, test_label, cfg.bins)
        calibrated_bins[name] = reliability(test_p, test_label, cfg.bins)
        row = {
            "val_ece_raw": _round(reliability(score, fit_set.label, cfg.bins).ece),
            "test_ece_raw": _round(raw_bins[name].ece),
            "test_ece_calibrated": _round(calibrated_bins[name].ece),
            "test_accuracy_raw": _round(np.mean((test_score >= 0.5) == test_label)),
            "test_accuracy_calibrated": _round(np.mean((test_p >= 0.5) == test_label)),
            "breakpoints": len(calibration.scores),
        }
        summary["classifiers"][name] = row
        print(f"calibrate: {name}: ECE on test {row['test_ece_raw']:.4f} raw, "
              f"{row['test_ece_calibrated']:.4f} calibrated", flush=True)
    write_json(calibration_file, {
        "set": cfg.set, "set_sha256": file_sha256(fit_file),
        "classifiers": {name: {**c.to_dict(), "source_sha256": file_sha256(files[name])}
                        for name, c in calibrations.items()}})
    write_json(summary_file, summary)
    save_png(reliability_figure(raw_bins, calibrated_bins, evaluate.test_set), figure_file)
    with tracking.start_run("calibrate", params=flatten({"calibration": {"set": cfg.set,
                                                                         "bins": cfg.bins}}),
                            started=began):
        import mlflow

        mlflow.log_metrics({f"{name}.{key}": float(value)
                            for name, row in summary["classifiers"].items()
                            for key, value in row.items() if value is not None})
        mlflow.log_artifact(str(summary_file))
        mlflow.log_artifact(str(figure_file))
    return summary


def _predictions(path: Path, test_set: str, names: list[str]) -> dict[str, np.ndarray]:
    """The evaluate stage's test labels and each classifier's P, checked to be of
    ``test_set``."""
    from quadtrav.npz import load_npz

    arrays, meta = load_npz(path, "test predictions",
                            required=["label", *(f"prob_{name}" for name in names)],
                            missing_hint=" (run `dvc repro evaluate`)")
    if meta.get("set") != test_set:
        raise QuadtravError(path, f"predictions of set '{meta.get('set')}', evaluate.test_set "
                                  f"is '{test_set}' (run `dvc repro evaluate`)")
    return arrays


def _round(value: float) -> float | None:
    value = float(value)
    return None if not np.isfinite(value) else round(value, 6)


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.evaluate.calibrate", __doc__, "calibration.bins=10", run,
              argv)


if __name__ == "__main__":
    main()
