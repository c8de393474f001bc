"""One protocol run: a setup's seed trained on a split and scored on its test part.

Each result is kept in ``data/protocols/<setup>/<split>/s<seed>.result.json`` (beside the
trainer's own files) under a key of what it was made from: the seed's whole config, the
sha256 of the set it splits, the split's settings, the threshold and bootstrap, and the
code of this module and of :mod:`quadtrav.protocols.splits` with everything they import
(the trainer's included), so a change to the stage's reporting keeps what was trained.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from quadtrav.ablation.stage import seed_config
from quadtrav.atomic import write_json
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.metrics import bootstrap_intervals, classification_metrics
from quadtrav.fingerprint import code_sha256
from quadtrav.protocols.config import ProtocolsConfig
from quadtrav.protocols.splits import Split, patch_split, trajectory_split

SPLIT_OF = {"trajectories": "trajectories", "patches": "patches",
            "patches_test_as_val": "patches"}
"""The split each trained protocol trains on (the two patch protocols share theirs)."""
METRICS = ("accuracy", "auc", "fpr")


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


def make_split(name: str, source: PatchSet, cfg: ProtocolsConfig) -> Split:
    """The split ``name`` of ``source``; one error where a side of it would be empty."""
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


def held_out_terrains(setup: str, cell: str, seeds: list[int], ablation_dir: Path,
                      test: PatchSet, threshold: float, resamples: int) -> dict[str, Any]:
    """The ``terrains`` protocol: each seed's checkpoint of the cell on the test set."""
    from quadtrav.evaluate.classifiers import CNNClassifier

    per_seed = {}
    for seed in seeds:
        checkpoint = ablation_dir / cell / f"s{seed}" / "best.ckpt"
        if not checkpoint.is_file():
            raise QuadtravError(checkpoint, f"missing (run `dvc repro ablation@{cell}`)")
        print(f"protocols {setup}: terrains, seed {seed}: the cell's checkpoint on the test set",
              flush=True)
        prob = CNNClassifier.from_checkpoint(checkpoint).predict(test.patches)
        per_seed[f"s{seed}"] = score(test.label, prob, test.terrain, threshold, resamples)
    return per_seed


def split_parts(source: PatchSet, split: Split) -> dict[str, PatchSet]:
    """The train, val and test parts of a split."""
    return {side: source.subset(getattr(split, side), split=side)
            for side in ("train", "val", "test")}


def trained_seed(setup: str, cell: str, split_name: str, parts: dict[str, PatchSet],
                 source_sha: str, seed: int, params: Path, overrides: list[str],
                 cfg: ProtocolsConfig, threshold: float, code: str,
                 out_dir: Path) -> dict[str, Any]:
    """One seed of a cell trained on a split: per trained protocol on it, the test split's
    scores at the epoch that protocol's validation data picks. Cached under its key."""
    loaded, model = seed_config(params, overrides, cell, seed)
    base = loaded.models[model].train_set
    loaded.models[model].train_set = f"{base}[{split_name}:train]"
    loaded.train.val_set = f"{base}[{split_name}:val]"
    split_key = {"name": split_name, "seed": cfg.seed,
                 **({"holdout_share": cfg.holdout_share} if split_name == "trajectories"
                    else {"fractions": list(cfg.fractions)})}
    key = {"model": OmegaConf.to_container(loaded.models[model], resolve=True),
           "train": OmegaConf.to_container(loaded.train, resolve=True),
           "source": source_sha, "split": split_key, "threshold": threshold,
           "bootstrap": cfg.bootstrap, "code": code}
    seed_dir = out_dir / setup / split_name
    cache = seed_dir / f"s{seed}.result.json"  # beside the trainer's s<seed>.json
    if cache.is_file():
        try:
            cached = json.loads(cache.read_text())
        except (OSError, ValueError):
            cached = {}
        if cached.get("key") == key:
            print(f"protocols {setup}: {split_name}, seed {seed}: done before, kept", flush=True)
            return cached["result"]
    from quadtrav.train.callbacks import SetScorer
    from quadtrav.train.patches import patch_tensors
    from quadtrav.train.stage import TrainingData, train_model

    size = loaded.models[model].patch_size

    def tensors(side: str) -> Any:  # validation and test parts may hold one class
        return patch_tensors(parts[side], Path(f"{base}[{split_name}:{side}]"), size,
                             both_classes=side == "train")

    split_sha = hashlib.sha256(json.dumps([source_sha, split_key]).encode()).hexdigest()
    data = TrainingData(tensors("train"), tensors("val"),
                        {"train": f"{split_sha}:train", "val": f"{split_sha}:val"})
    scorer = SetScorer(tensors("test").patches)
    print(f"protocols {setup}: {split_name}, seed {seed}: training", flush=True)
    metrics = train_model(loaded, model, params, str(params), name=f"s{seed}",
                          run_label=f"protocol-{setup}-{split_name}-s{seed}",
                          extra_tags={"protocol_split": split_name, "setup": setup,
                                      "cell": cell},
                          models_dir=seed_dir, reports_dir=seed_dir, data=data,
                          callbacks=[scorer])
    test = parts["test"]
    accuracy = {epoch: float(((prob >= threshold) == (test.label == 1)).mean())
                for epoch, prob in scorer.probs.items()}
    by_test = max(sorted(accuracy), key=lambda epoch: accuracy[epoch])  # first of the best
    chosen = {protocol: metrics["best_epoch"] if protocol != "patches_test_as_val" else by_test
              for protocol, of in SPLIT_OF.items() if of == split_name}
    result = {protocol: {**score(test.label, scorer.probs[epoch], test.terrain, threshold,
                                 cfg.bootstrap),
                         "epoch": epoch, "stopped_early": bool(metrics["stopped_early"])}
              for protocol, epoch in chosen.items()}
    write_json(cache, {"key": key, "result": result})
    return result
