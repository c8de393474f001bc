"""One protocol run: a setup's seed trained on a split by the protocols' budget, and scored.

Every run checks its validation, test and training data ``budget.checks_per_pass`` times a
pass over its training part (each check follows ``ceil(n / checks_per_pass)`` freshly drawn
training samples), and keeps, per check, the validation accuracy and loss, the test split's
P(traversable) and the accuracy on a seeded subsample of the training part in evaluation
mode (what a memorising model reaches). Every seed trains until its validation accuracy
has not improved for ``budget.patience_passes`` passes, at most ``budget.max_passes``.

Each protocol picks its check by its own rule: the best validation check (the first of the
best), or, for ``patches_test_as_val``, the best test check, as IDSIA's released code does
when it passes the test arrays as validation data (:func:`pick_checks`). The two patch
protocols share one run per seed.

Each result is kept in ``data/protocols/<setup>/<split>/s<seed>.result.json`` (beside the
trainer's own files) under a key of what it was made from: the seed's model and trainer
config (the budget as it sets them), the sha256 of every set it reads, the split's
settings, the threshold, bootstrap and training subsample, and the code of this
module and of :mod:`quadtrav.protocols.splits` with everything they import (the trainer's
included), so a change to the stage's reporting keeps what was trained.
"""

from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from quadtrav import tracking
from quadtrav.ablation.stage import seed_config
from quadtrav.atomic import write_json
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.metrics import bootstrap_intervals, classification_metrics
from quadtrav.fingerprint import code_sha256
from quadtrav.protocols.config import Budget, ProtocolsConfig
from quadtrav.protocols.splits import Split, patch_split, trajectory_split

SPLIT_OF = {"terrains": "terrains", "trajectories": "trajectories", "patches": "patches",
            "patches_test_as_val": "patches"}
"""The split each protocol trains on (the two patch protocols share theirs)."""
PICKS_BY_TEST = ("patches_test_as_val",)
"""The protocols that pick their check by test accuracy; every other one by validation."""
METRICS = ("accuracy", "auc", "fpr")
CURVE_COLUMNS = ("setup", "split", "seed", "check", "passes", "train_acc", "train_acc_running",
                 "train_loss", "val_acc", "val_loss", "test_acc")
"""The columns of ``reports/protocols/curves.csv``: one row per check of every run.
``train_acc`` is the evaluation-mode accuracy on the training subsample;
``train_acc_running`` and ``train_loss`` the trainer's running figures over the check's
batches (dropout on, mirrored)."""


def runs_code() -> str:
    """The hash of the code a run's result depends on."""
    return code_sha256(__name__, "quadtrav.protocols.splits", "quadtrav.train.stage")


def score(label: np.ndarray, prob: np.ndarray, terrain: np.ndarray, threshold: float,
          resamples: int) -> dict[str, Any]:
    """Accuracy with its 95% interval over test terrains, AUC, FPR, samples and balance."""
    label = label.astype(np.int64)
    metrics = classification_metrics(label, prob, threshold)
    low, high = bootstrap_intervals(label, prob, terrain, n_resamples=resamples,
                                    threshold=threshold)["accuracy"]

    def rounded(value: float) -> float | None:
        return round(float(value), 6) if np.isfinite(value) else None

    return {**{key: rounded(metrics[key]) for key in METRICS},
            "accuracy_interval": [rounded(low), rounded(high)],
            "samples": int(len(label)), "traversable_share": rounded(label.mean())}


def pick_checks(rows: list[dict[str, float]], protocols: list[str]) -> dict[str, int]:
    """Per protocol, the check its rule picks from a run's ``rows`` (each with ``check``,
    ``val_acc`` and ``test_acc``): the first of the best validation checks, or of the best
    test checks for :data:`PICKS_BY_TEST`."""
    if not rows:
        raise ValueError("a run with no check picks none")
    picks = {}
    for protocol in protocols:
        key = "test_acc" if protocol in PICKS_BY_TEST else "val_acc"
        best = max(row[key] for row in rows)
        picks[protocol] = next(int(row["check"]) for row in rows if row[key] == best)
    return picks


def make_split(name: str, source: PatchSet, cfg: ProtocolsConfig) -> Split:
    """The split ``name`` (trajectories or patches) of ``source``; one error where a side of
    it would be empty."""
    where = f"data/datasets/{source.meta.get('set', 'dataset')}.npz"
    if name == "trajectories":
        try:
            split = trajectory_split(source, cfg.holdout_share, cfg.seed)
        except ValueError as exc:
            raise QuadtravError(where, str(exc)) from exc
    else:
        split = patch_split(len(source), cfg.fractions, cfg.seed)
    for side in ("train", "val", "test"):
        if not len(getattr(split, side)):
            raise QuadtravError(where, f"the {name} split leaves no {side} samples (too few "
                                       "starts or patches; see protocols.holdout_share and "
                                       "protocols.fractions)")
    return split


def split_settings(name: str, cfg: ProtocolsConfig) -> dict[str, Any]:
    """What a split is made from besides the set: the part of the config it reads."""
    if name == "terrains":
        return {"name": name}
    return {"name": name, "seed": cfg.seed,
            **({"holdout_share": cfg.holdout_share} if name == "trajectories"
               else {"fractions": list(cfg.fractions)})}


def split_parts(name: str, source: PatchSet, cfg: ProtocolsConfig, val: PatchSet | None,
                test: PatchSet | None) -> dict[str, PatchSet]:
    """The train, val and test parts of a protocol's split: for ``terrains`` the whole
    training set, the validation set and the held-out test set (other terrains); else
    three disjoint parts of the training set."""
    if name == "terrains":
        if val is None or test is None:
            raise ValueError("the terrains split needs the validation and test sets")
        return {"train": source, "val": val, "test": test}
    split = make_split(name, source, cfg)
    return {side: source.subset(getattr(split, side), split=side)
            for side in ("train", "val", "test")}


def train_rows(budget: Budget, n_train: int) -> int:
    """Training samples between two checks: ``ceil(n_train / checks_per_pass)``."""
    return max(1, math.ceil(n_train / budget.checks_per_pass))


@dataclass(frozen=True)
class RunJob:
    """One seed of a setup to train on one split; everything a worker process needs: the
    whole config it trains by (resolved when the stage started, so an edit of params.yaml
    meanwhile changes nothing), and the set files (read there, not sent)."""

    setup: str
    cell: str
    split: str
    seed: int
    model: str
    config: dict[str, Any]
    """The whole resolved config, the trainer set by :func:`run_config`."""
    params: str
    """Where the config came from (for the run's messages and tags)."""
    source_file: str
    val_file: str | None
    test_file: str | None
    out_dir: str
    key: dict[str, Any]
    store: str
    """The MLflow tracking URI the run logs to."""

    @property
    def name(self) -> str:
        return f"{self.setup} {self.split} s{self.seed}"

    @property
    def cache(self) -> Path:
        return Path(self.out_dir) / self.setup / self.split / f"s{self.seed}.result.json"


def run_config(params: Path, overrides: list[str], cell: str, seed: int, n_train: int,
               budget: Budget, num_threads: int, progress: bool) -> tuple[Any, str]:
    """The seed's whole config (its cell's model, training set and optimizer) with the
    trainer set by the budget: a check every ``ceil(n / checks_per_pass)`` samples,
    patience and cap in checks, and ``num_threads`` torch threads."""
    loaded, model = seed_config(params, overrides, cell, seed)
    per_check = train_rows(budget, n_train)
    checks = budget.max_checks()
    loaded.train.merge_with({"epoch_samples": per_check, "max_epochs": checks,
                             "max_samples": checks * per_check,
                             "patience": budget.patience_checks(),
                             "num_threads": num_threads, "progress_bar": progress})
    return loaded, model


def run_key(split: str, loaded: Any, model: str, hashes: dict[str, str],
            cfg: ProtocolsConfig, threshold: float, code: str) -> dict[str, Any]:
    """What a run's result depends on (its cache key): ``loaded`` as :func:`run_config`
    sets it, the sha256 of what each side of the split is cut from."""
    train = OmegaConf.to_container(loaded.train, resolve=True)
    assert isinstance(train, dict)
    train.pop("progress_bar")  # how the run shows progress, not what it trains
    return {"model": OmegaConf.to_container(loaded.models[model], resolve=True),
            "train": train, "data": hashes, "split": split_settings(split, cfg),
            "threshold": threshold, "bootstrap": cfg.bootstrap,
            "train_scored": cfg.train_scored, "code": code}


def kept_result(job: RunJob) -> dict[str, Any] | None:
    """A run's result from an earlier stage run, if it was made from the same key."""
    if not job.cache.is_file():
        return None
    try:
        cached = json.loads(job.cache.read_text())
    except (OSError, ValueError):
        return None
    return cached["result"] if cached.get("key") == job.key else None


class _Prefixed:
    """A text stream that starts every line it writes with a run's name, so the lines of
    trainings side by side can be told apart."""

    def __init__(self, stream: Any, prefix: str):
        self.stream, self.prefix, self.fresh = stream, prefix, True

    def write(self, text: str) -> int:
        for part in text.splitlines(keepends=True):
            if self.fresh:
                self.stream.write(self.prefix)
            self.stream.write(part)
            self.fresh = part.endswith("\n")
        return len(text)

    def flush(self) -> None:
        self.stream.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.stream, name)


def train_run(job: RunJob, cfg: ProtocolsConfig, threshold: float,
              protocols: list[str], side_by_side: bool) -> dict[str, Any]:
    """Train one run and score it: its rows (one per check), each protocol's pick and its
    test scores there. Writes the result under its key, last, and returns it."""
    os.environ[tracking.ENV_URI] = job.store
    if side_by_side:
        sys.stdout = _Prefixed(sys.stdout, f"[{job.name}] ")  # type: ignore[assignment]
    source = PatchSet.load(job.source_file)
    val = PatchSet.load(job.val_file) if job.val_file else None
    test = PatchSet.load(job.test_file) if job.test_file else None
    parts = split_parts(job.split, source, cfg, val, test)
    n_train = len(parts["train"])
    loaded, model = OmegaConf.create(job.config), job.model

    from quadtrav.train.callbacks import SetScorer
    from quadtrav.train.patches import patch_tensors
    from quadtrav.train.stage import TrainingData, train_model

    size = loaded.models[model].patch_size
    base = loaded.models[model].train_set

    def tensors(part: PatchSet, side: str) -> Any:  # validation and test may hold one class
        return patch_tensors(part, Path(f"{base}[{job.split}:{side}]"), size,
                             both_classes=side == "train")

    if job.split != "terrains":
        loaded.models[model].train_set = f"{base}[{job.split}:train]"
        loaded.train.val_set = f"{base}[{job.split}:val]"
    data = TrainingData(tensors(parts["train"], "train"), tensors(parts["val"], "val"),
                        {"train": job.key["data"]["train"], "val": job.key["data"]["val"]})
    rng = np.random.default_rng([cfg.seed, job.seed])
    scored = np.sort(rng.choice(n_train, min(cfg.train_scored, n_train), replace=False))
    train_part = parts["train"].subset(scored)
    test_scorer = SetScorer(tensors(parts["test"], "test").patches)
    train_scorer = SetScorer(tensors(train_part, "train-scored").patches)
    seed_dir = Path(job.out_dir) / job.setup / job.split
    print(f"protocols {job.name}: training on {n_train:,} patches, a check every "
          f"{train_rows(cfg.budget, n_train):,} samples", flush=True)
    metrics = train_model(loaded, model, job.params, job.params, name=f"s{job.seed}",
                          run_label=f"protocol-{job.setup}-{job.split}-s{job.seed}",
                          extra_tags={"protocol_split": job.split, "setup": job.setup,
                                      "cell": job.cell},
                          models_dir=seed_dir, reports_dir=seed_dir, data=data,
                          callbacks=[test_scorer, train_scorer])
    rows = check_rows(seed_dir / f"s{job.seed}_curves.csv", test_scorer.probs,
                      train_scorer.probs, parts["test"].label, train_part.label, threshold,
                      train_rows(cfg.budget, n_train) / n_train)
    mine = [p for p in protocols if SPLIT_OF[p] == job.split]
    picks = pick_checks(rows, mine)
    test = parts["test"]
    scores = {}
    for protocol in mine:
        check = picks[protocol]
        row = rows[check - 1]
        scores[protocol] = {**score(test.label, test_scorer.probs[check], test.terrain,
                                    threshold, cfg.bootstrap),
                            "check": check, "passes": row["passes"],
                            "train_acc": row["train_acc"], "val_acc": row["val_acc"]}
    result = {"rows": rows, "picks": picks, "scores": scores,
              "checks_run": len(rows), "stopped_early": bool(metrics["stopped_early"]),
              "train_samples": n_train, "val_samples": len(parts["val"]),
              "test_samples": len(test),
              "test_terrains": int(len(np.unique(test.terrain))),
              "wall_s": metrics["wall_s"], "train_samples_per_s": metrics["train_samples_per_s"]}
    write_json(job.cache, {"key": job.key, "result": result})
    print(f"protocols {job.name}: {len(rows)} checks in {metrics['wall_s'] / 60:.1f} min; "
          + ", ".join(f"{p} picks check {c} ({rows[c - 1]['passes']:.2f} passes): test "
                      f"{100 * scores[p]['accuracy']:.1f}%" for p, c in picks.items()),
          flush=True)
    return result


def check_rows(curves_file: Path, test_probs: dict[int, np.ndarray],
               train_probs: dict[int, np.ndarray], test_label: np.ndarray,
               train_label: np.ndarray, threshold: float, passes_per_check: float
               ) -> list[dict[str, float]]:
    """One row per check: the trainer's curve (``train_loss``, running ``train_acc``,
    ``val_loss``, ``val_acc``) joined with the test accuracy and the evaluation-mode
    accuracy on the training subsample at that check."""
    import csv

    with curves_file.open() as handle:
        curve = list(csv.DictReader(handle))
    rows = []
    for entry in curve:
        check = int(entry["epoch"])
        rows.append({
            "check": check, "passes": round(check * passes_per_check, 4),
            "train_acc": _accuracy(train_probs[check], train_label, threshold),
            "train_acc_running": round(float(entry["train_acc"]), 6),
            "train_loss": round(float(entry["train_loss"]), 6),
            "val_acc": round(float(entry["val_acc"]), 6),
            "val_loss": round(float(entry["val_loss"]), 6),
            "test_acc": _accuracy(test_probs[check], test_label, threshold)})
    return rows


def _accuracy(prob: np.ndarray, label: np.ndarray, threshold: float) -> float:
    return round(float(np.mean((prob >= threshold) == (label == 1))), 6)
