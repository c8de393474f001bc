"""Held-out-terrain rows from the headline models: trained once, by the train stage.

The ``terrains`` protocol of a setup trains the setup's model on its whole training set,
validated on ``train.val_set``: that is the train stage's own run of the model
(``train@baseline``, ``train@improved``) when the setup's cell is the model as configured
(same section, same optimizer, same training set) and the protocols' seed is the trainer's.
With ``protocols.held_out_runs: headline`` the stage then takes that run instead of
training it again: its curve (``reports/train/<model>_curves.csv``), its best check (the
checkpoint ``data/models/<model>/best.ckpt``, the first of the best validation checks, as
:func:`quadtrav.protocols.runs.pick_checks` picks), scored here on the held-out test set and
on the protocols' seeded training subsample. So the row is trained by the train stage's
rule (a check every ``train.epoch_samples`` samples, patience ``train.patience`` checks, to
its plateau) and the test set is scored at the picked check only: the curve's test and
training-subsample accuracies are blank at every other check.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from quadtrav.ablation.stage import seed_config
from quadtrav.atomic import write_json
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.fingerprint import code_sha256, file_sha256
from quadtrav.protocols.config import HELD_OUT_RUNS, ProtocolsConfig
from quadtrav.protocols.runs import RunJob, _accuracy, score

MODELS_DIR = Path("data/models")
TRAIN_REPORTS = Path("reports/train")
HEADLINE, TRAINED = HELD_OUT_RUNS


def headline_code() -> str:
    """The hash of the code a reused row's result depends on (this module's closure)."""
    return code_sha256(__name__)


def headline_model(params: Path, overrides: list[str], loaded: Any, setup: str, cell: str,
                   cfg: ProtocolsConfig, section: str) -> str:
    """The model whose train-stage run is ``cell`` trained on its whole training set; one
    error, naming what differs, where the headline run is not that training."""
    seeds = list(cfg.seeds)
    train_seed = int(loaded.train.seed)
    config, model = seed_config(params, overrides, cell, train_seed)
    wanted = OmegaConf.to_container(config.models[model], resolve=True)
    headline = OmegaConf.to_container(loaded.models[model], resolve=True)
    assert isinstance(wanted, dict) and isinstance(headline, dict)
    differs = [key for key in sorted(set(wanted) | set(headline))
               if wanted.get(key) != headline.get(key)]
    problems = []
    if differs:
        problems.append(f"cell {cell} differs from models.{model} in "
                        + ", ".join(differs))
    if seeds != [train_seed]:
        problems.append(f"seeds {seeds} are not the trainer's [{train_seed}] (train.seed)")
    if problems:
        raise QuadtravError(
            f"{params}: {section}.setups.{setup}",
            f"held_out_runs: {HEADLINE} takes the terrains row from train@{model}, but "
            + "; ".join(problems) + f" (set {section}.held_out_runs={TRAINED} to train it "
            "here)")
    return model


@dataclass(frozen=True)
class HeadlineJob:
    """One setup's terrains row taken from its model's train-stage run: what a worker
    needs to score it (the files, read there), and the key its result is kept under."""

    setup: str
    cell: str
    model: str
    seed: int
    checkpoint: str
    metrics_file: str
    curves_file: str
    source_file: str
    test_file: str
    samples_per_check: int
    out_dir: str
    key: dict[str, Any]
    split: str = "terrains"

    # a trained run's name and result file (the stage resumes and reports both alike)
    name = RunJob.name
    cache = RunJob.cache


def headline_job(setup: str, cell: str, model: str, loaded: Any, source_file: Path,
                 n_train: int, test_file: Path, set_hashes: dict[str, str],
                 cfg: ProtocolsConfig, threshold: float, out_dir: Path,
                 models_dir: Path = MODELS_DIR,
                 reports_dir: Path = TRAIN_REPORTS) -> HeadlineJob:
    """The job for ``setup``'s terrains row from ``train@<model>``'s outputs, checked to be
    that training (one error naming the file where they are missing or another run's).
    ``set_hashes``: the sha256 of the ``train``, ``val`` and ``test`` sets, as the stage
    hashed them once for the split."""
    checkpoint = models_dir / model / "best.ckpt"
    metrics_file = reports_dir / f"{model}.json"
    curves_file = reports_dir / f"{model}_curves.csv"
    for path in (checkpoint, metrics_file, curves_file):
        if not path.is_file():
            raise QuadtravError(path, f"missing: the terrains row of setup {setup} is "
                                      f"train@{model}'s run (dvc repro train@{model})")
    from quadtrav.train.checkpoint import read_checkpoint

    info = read_checkpoint(checkpoint)["info"]
    expected = {"model": model, "seed": int(loaded.train.seed),
                "train_set": str(loaded.models[model].train_set),
                "val_set": str(loaded.train.val_set),
                "optimizer": str(loaded.models[model].optimizer.name)}
    wrong = [f"{key} {info.get(key)!r}, not {value!r}" for key, value in expected.items()
             if info.get(key) != value]
    if wrong:
        raise QuadtravError(checkpoint, "trained as another run than the configured "
                            f"train@{model} ({'; '.join(wrong)}): dvc repro train@{model}")
    from quadtrav.train.config import train_config

    per_check = train_config(loaded).samples_per_epoch(n_train)
    key = {"checkpoint": file_sha256(checkpoint), "metrics": file_sha256(metrics_file),
           "curves": file_sha256(curves_file), **{side: set_hashes[side] for side in
                                                   ("train", "val", "test")},
           "threshold": threshold, "bootstrap": cfg.bootstrap,
           "train_scored": cfg.train_scored, "seed": cfg.seed,
           "samples_per_check": per_check, "code": headline_code()}
    return HeadlineJob(setup, cell, model, int(loaded.train.seed), str(checkpoint.resolve()),
                       str(metrics_file.resolve()), str(curves_file.resolve()),
                       str(source_file.resolve()), str(test_file.resolve()), per_check,
                       str(out_dir.resolve()), key)


def headline_run(job: HeadlineJob, cfg: ProtocolsConfig, threshold: float,
                 num_threads: int = 0) -> dict[str, Any]:
    """Score the headline checkpoint on the test set and the training subsample (on
    ``num_threads`` torch threads, 0 = as they are); its rows (the train stage's curve),
    pick and scores in the shape of a trained run's result. Writes the result under its
    key, last, and returns it."""
    import torch

    from quadtrav.evaluate.classifiers import CNNClassifier

    if num_threads:
        torch.set_num_threads(num_threads)

    metrics = json.loads(Path(job.metrics_file).read_text())
    check = int(metrics["best_epoch"])
    source = PatchSet.load(job.source_file)
    test = PatchSet.load(job.test_file)
    n_train = len(source)
    rng = np.random.default_rng([cfg.seed, job.seed])  # the subsample a trained run scores
    scored = np.sort(rng.choice(n_train, min(cfg.train_scored, n_train), replace=False))
    train_part = source.subset(scored)
    classifier = CNNClassifier.from_checkpoint(job.checkpoint)
    test_prob = classifier.predict(test.patches)
    train_prob = classifier.predict(train_part.patches)

    train_at = _accuracy(train_prob, train_part.label, threshold)
    test_at = _accuracy(test_prob, test.label, threshold)
    with Path(job.curves_file).open() as handle:
        curve = list(csv.DictReader(handle))
    rows = []
    for entry in curve:
        at = int(entry["epoch"])
        rows.append({
            "check": at, "passes": round(at * job.samples_per_check / n_train, 4),
            "train_acc": train_at if at == check else None,
            "train_acc_running": round(float(entry["train_acc"]), 6),
            "train_loss": round(float(entry["train_loss"]), 6),
            "val_acc": round(float(entry["val_acc"]), 6),
            "val_loss": round(float(entry["val_loss"]), 6),
            "test_acc": test_at if at == check else None})
    if not 1 <= check <= len(rows):
        raise QuadtravError(job.metrics_file, f"best_epoch {check} is not a check of "
                                              f"{job.curves_file} ({len(rows)} checks)")
    row = rows[check - 1]
    scores = {"terrains": {**score(test.label, test_prob, test.terrain, threshold,
                                   cfg.bootstrap),
                           "check": check, "passes": row["passes"],
                           "train_acc": row["train_acc"], "val_acc": row["val_acc"]}}
    result = {"rows": rows, "picks": {"terrains": check}, "scores": scores,
              "checks_run": len(rows), "stopped_early": bool(metrics["stopped_early"]),
              "train_samples": n_train, "val_samples": int(metrics["val_samples"]),
              "test_samples": len(test),
              "test_terrains": int(len(np.unique(test.terrain))),
              "wall_s": float(metrics["wall_s"]),
              "train_samples_per_s": float(metrics["train_samples_per_s"]),
              "trained_by": f"train@{job.model}"}
    write_json(job.cache, {"key": job.key, "result": result})
    print(f"protocols {job.name}: train@{job.model}'s run, its best check {check} of "
          f"{len(rows)} ({row['passes']:.2f} passes): test "
          f"{100 * scores['terrains']['accuracy']:.1f}%", flush=True)
    return result
