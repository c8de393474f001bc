"""The ``protocols`` stage: the paper's two setups under four evaluation protocols.

    python -m quadtrav.protocols [--params params.yaml] [key=value ...]

The paper does not say how its test set was drawn. Each setup of ``protocols.setups`` (an
ablation cell: architecture, training set, optimizer, the grid's budget and seeds) is
trained and scored under each protocol of ``protocols.protocols``
(``conf/protocols/default.yaml`` describes them): held-out terrains (the cell's own seeds,
``data/ablation/``, on the held-out test set), held-out trajectories, a random patch split,
and the patch split with its test part also the validation data. Every run stops early on
its own protocol's validation data, as the grid's runs do on ``val``.

``patches`` and ``patches_test_as_val`` train on the same split with the same seed, so their
weights follow one path; one run serves both: after each validation pass the test split is
scored (:class:`~quadtrav.train.callbacks.SetScorer`), ``patches`` reports the epoch its
validation split picks and ``patches_test_as_val`` the epoch the test split picks. That is
the same as training twice while early stopping does not end the run before its budget (the
grid's: two checks, patience 2); a run that stopped early says so (``stopped_early``).

Writes ``reports/protocols.json`` (DVC metrics): per setup and protocol, each seed's test
accuracy with a 95% interval (a bootstrap over the test split's terrains), AUC and FPR,
their mean and sd over seeds, the split's sizes and its **leakage**: the share of test
patches with a training patch of the same map within ``protocols.leakage`` (5 cm and 5
degrees). And ``reports/protocols.png``. Each seed's result is kept in
``data/protocols/<setup>/<split>/s<seed>.result.json`` under a key of everything it was
made from (:mod:`quadtrav.protocols.runs`), so an interrupted stage resumes with the next
seed.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from quadtrav import tracking
from quadtrav.atomic import write_json
from quadtrav.config import load_params, run_stage
from quadtrav.evaluate.config import evaluate_config
from quadtrav.evaluate.stage import load_set
from quadtrav.fingerprint import file_sha256
from quadtrav.protocols.config import PROTOCOLS, protocols_config
from quadtrav.protocols.runs import (
    METRICS,
    SPLIT_OF,
    held_out_terrains,
    make_split,
    runs_code,
    split_parts,
    trained_seed,
)
from quadtrav.protocols.splits import leakage

DATA_DIR = Path("data/datasets")
ABLATION_DIR = Path("data/ablation")
OUT_DIR = Path("data/protocols")
REPORT = Path("reports/protocols.json")
FIGURE = Path("reports/protocols.png")


def summary(per_seed: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Mean and sample sd over seeds of each metric (None where a seed's is undefined, as
    the AUC of a one-class test split), and the mean interval bounds."""
    rows = list(per_seed.values())

    def column(key: str) -> np.ndarray:
        return np.array([np.nan if row[key] is None else row[key] for row in rows], float)

    def finite(value: float) -> float | None:
        return round(float(value), 6) if np.isfinite(value) else None

    bounds = np.array([[np.nan if b is None else b for b in row["accuracy_interval"]]
                       for row in rows], float)
    return {"mean": {k: finite(column(k).mean()) for k in METRICS},
            "std": {k: finite(column(k).std(ddof=1)) if len(rows) > 1 else 0.0
                    for k in METRICS},
            "accuracy_interval": [finite(v) for v in bounds.mean(axis=0)],
            "test_samples": rows[0]["samples"],
            "test_traversable_share": rows[0]["traversable_share"]}


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        data_dir: Path = DATA_DIR, ablation_dir: Path = ABLATION_DIR,
        out_dir: Path = OUT_DIR, report: Path = REPORT, figure: Path = FIGURE
        ) -> dict[str, Any]:
    began = time.time()
    overrides = list(overrides or [])
    loaded = load_params(params, overrides)
    cfg, ablation = protocols_config(loaded, params)
    evaluate = evaluate_config(loaded, params)
    threshold = evaluate.threshold
    test_file = data_dir / f"{evaluate.test_set}.npz"
    test = load_set(test_file) if "terrains" in cfg.protocols else None
    code = runs_code()
    setups: dict[str, Any] = {}
    for setup, cell_name in cfg.setups.items():
        cell = ablation.cells[cell_name]
        source_file = data_dir / f"{cell.train_set}.npz"
        source = load_set(source_file)
        source_sha = file_sha256(source_file)
        entries: dict[str, Any] = {}
        if test is not None:
            per_seed = held_out_terrains(setup, cell_name, ablation.seeds, ablation_dir, test,
                                         threshold, cfg.bootstrap)
            entries["terrains"] = {
                "train_samples": len(source), "val_set": loaded.train.val_set,
                "test_set": evaluate.test_set, "test_terrains": len(test.meta["terrains"]),
                "leakage": round(leakage(source, test, cfg.leakage.xy_m,
                                         cfg.leakage.yaw_deg), 6),
                "per_seed": per_seed, **summary(per_seed)}
        for split_name in dict.fromkeys(SPLIT_OF[p] for p in cfg.protocols if p in SPLIT_OF):
            split = make_split(split_name, source, cfg)
            parts = split_parts(source, split)
            shared = {"train_samples": len(split.train), "val_samples": len(split.val),
                      "test_terrains": int(len(np.unique(source.terrain[split.test]))),
                      "leakage": round(leakage(parts["train"], parts["test"],
                                               cfg.leakage.xy_m, cfg.leakage.yaw_deg), 6)}
            results = {f"s{seed}": trained_seed(setup, cell_name, split_name, parts,
                                                source_sha, seed, params, overrides, cfg,
                                                threshold, code, out_dir)
                       for seed in ablation.seeds}
            for protocol in cfg.protocols:
                if SPLIT_OF.get(protocol) == split_name:
                    per_seed = {seed: result[protocol] for seed, result in results.items()}
                    entries[protocol] = {**shared, "split": split_name, "per_seed": per_seed,
                                         **summary(per_seed)}
        setups[setup] = {"cell": cell_name, "train_set": cell.train_set,
                         "train_terrains": len(source.meta["terrains"]),
                         "protocols": {p: entries[p] for p in PROTOCOLS if p in entries}}
    paper = {name: row.accuracy for name, row in evaluate.paper.items()}
    result = {"setups": setups, "paper": paper, "seeds": list(ablation.seeds),
              "threshold": threshold}
    write_json(report, result)
    from quadtrav.figures import save_png
    from quadtrav.protocols.report import protocols_figure

    save_png(protocols_figure(result), figure)
    with tracking.start_run("protocols", params={"setups": json.dumps(cfg.setups),
                                                 "seed": cfg.seed}, started=began):
        import mlflow

        mlflow.log_metrics({f"{setup}.{protocol}.{key}": value
                            for setup, entry in setups.items()
                            for protocol, row in entry["protocols"].items()
                            for key, value in (("accuracy_mean", row["mean"]["accuracy"]),
                                               ("leakage", row["leakage"]))
                            if value is not None})
        mlflow.log_artifact(str(report))
        mlflow.log_artifact(str(figure))
    from quadtrav.protocols.report import protocols_summary

    print(protocols_summary(result))
    return result


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.protocols", __doc__, "protocols.setups={baseline: "
              "baseline-train12-adadelta}", run, argv)
