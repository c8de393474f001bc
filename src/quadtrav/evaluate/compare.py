"""The ``compare`` stage: the paper's table beside ours, and the ablation grid on test.

    python -m quadtrav.evaluate.compare [--params params.yaml] [key=value ...]

Every seed's checkpoint of every ablation cell (``data/ablation/<cell>/s<seed>/best.ckpt``)
is evaluated on the test set (cached in ``data/comparison/<cell>-s<seed>.json`` under the
sha256 of the checkpoint, its training record and the test set, the threshold and the hash
of every module this command imports, so rebuilding the report
re-evaluates only what changed). Writes:

- ``reports/comparison.md``: the paper's Table 1 beside our headline models
  (``reports/metrics/<name>.json`` from the ``evaluate`` stage) and the matching grid cells,
  each headline model's setup read from its checkpoint's record (the metrics file's
  ``provenance``) and marked where it is not the setup of its paper row's cell;
  the grid, mean and spread over seeds; every effect the grid isolates (two cells that
  differ in one factor only: data, architecture or optimizer);
- ``reports/comparison.png``: test accuracy of every cell and seed, with the paper's figures;
- ``reports/comparison.json`` (DVC metrics): per cell, the mean and sd over seeds.

Headline figures are set beside the grid's only if they were scored the same way: a
metrics file whose provenance names another threshold than ``evaluate.threshold``, or
another test file than the one loaded here (by sha256), or none (an older ``evaluate``), is
one :class:`~quadtrav.errors.QuadtravError` naming the file.
"""

from __future__ import annotations

import itertools
import json
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from quadtrav import tracking
from quadtrav.ablation.config import AblationConfig, CellConfig, ablation_config
from quadtrav.atomic import write_json, write_text
from quadtrav.ceiling.report import ceiling_section
from quadtrav.config import load_params, run_stage
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.config import EvaluateConfig, evaluate_config
from quadtrav.evaluate.metrics import classification_metrics
from quadtrav.evaluate.stage import DATA_DIR, GEOMETRIC, METRICS_DIR, load_set
from quadtrav.fingerprint import code_sha256, file_sha256
from quadtrav.npz import read_meta
from quadtrav.protocols.report import protocols_section

STAGE_MODULE = "quadtrav.evaluate.compare"
"""The stage's command: every module it imports is in each cached result's key."""
ABLATION_DIR = Path("data/ablation")
CACHE_DIR = Path("data/comparison")
REPORT = Path("reports/comparison.md")
FIGURE = Path("reports/comparison.png")
SUMMARY = Path("reports/comparison.json")
PROTOCOLS = Path("reports/protocols.json")
CEILING = Path("reports/ceiling.json")
TEST_KEYS = ("accuracy", "balanced_accuracy", "auc", "fpr")
TRAIN_KEYS = ("best_val_acc", "wall_s_to_best")
FACTORS = ("model", "train_set", "optimizer")
SETUP_KEYS = ("train_set", "filters", "optimizer")
"""What a headline model's setup is checked on against its paper row's cell."""
OPTIMIZER_NAMES = {"adadelta": "Adadelta", "adam": "Adam", "sgd": "SGD"}
"""How the report spells an optimizer's ``name`` (``conf/optimizer/``); others as named."""


def seed_results(cell: str, seed: int, ablation_dir: Path, cache_dir: Path, test: Any,
                 test_file: Path, test_sha: str, code_sha: str, threshold: float
                 ) -> dict[str, Any]:
    """Test metrics (cached) and training figures of one trained seed of a cell, from the
    test scores kept with its checkpoint when they are current, else scored here."""
    seed_dir = ablation_dir / cell
    checkpoint = seed_dir / f"s{seed}" / "best.ckpt"
    train_file = seed_dir / f"s{seed}.json"
    for path in (checkpoint, train_file):
        if not path.is_file():
            raise QuadtravError(path, "missing (run `dvc repro ablation`)")
    key = {"checkpoint": file_sha256(checkpoint), "training": file_sha256(train_file),
           "code": code_sha, "test": test_sha, "threshold": threshold}
    cache = cache_dir / f"{cell}-s{seed}.json"
    if cache.is_file():
        cached = json.loads(cache.read_text())
        if cached.get("key") == key:
            return cached["result"]
    from quadtrav.evaluate.scores import score, stored_scores

    prob = stored_scores(checkpoint, test_file)  # scored where it was trained, if current
    if prob is None:
        print(f"compare: {cell} seed {seed} on the test set", flush=True)
        prob = score(checkpoint, test)
    metrics = classification_metrics(test.label.astype(np.int64), prob, threshold)
    train = json.loads(train_file.read_text())
    result = {**{k: round(float(metrics[k]), 6) if np.isfinite(metrics[k]) else None
                 for k in TEST_KEYS},
              **{k: train[k] for k in TRAIN_KEYS}}
    write_json(cache, {"key": key, "result": result})
    return result


def summarise(rows: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Mean and sample sd over seeds of every figure."""
    keys = TEST_KEYS + TRAIN_KEYS
    columns = {k: [float("nan") if r[k] is None else float(r[k]) for r in rows] for k in keys}

    def finite(value: float) -> float | None:
        return round(value, 6) if np.isfinite(value) else None

    return {
        "mean": {k: finite(statistics.fmean(v)) for k, v in columns.items()},
        "std": {k: finite(statistics.stdev(v)) if len(v) > 1 else 0.0
                for k, v in columns.items()},
    }


def effects(cells: dict[str, CellConfig], summary: dict[str, Any]) -> list[dict[str, Any]]:
    """Every pair of cells that differ in exactly one factor: the change in mean test
    accuracy and its standard error (from the seeds' spread)."""
    found = []
    for a, b in itertools.combinations(cells, 2):
        differs = [f for f in FACTORS if getattr(cells[a], f) != getattr(cells[b], f)]
        if len(differs) != 1:
            continue
        factor = differs[0]
        low, high = sorted((a, b), key=lambda c: _factor_order(factor, getattr(cells[c],
                                                                                factor)))
        sa, sb = summary[low], summary[high]
        stderr = (sa["std"]["accuracy"] ** 2 / sa["seeds"]
                  + sb["std"]["accuracy"] ** 2 / sb["seeds"]) ** 0.5
        fixed = ", ".join(f"{getattr(cells[a], f)}" for f in FACTORS if f != factor)
        found.append({
            "factor": factor, "from": getattr(cells[low], factor),
            "to": getattr(cells[high], factor), "fixed": fixed, "cells": [low, high],
            "accuracy_change": round(sb["mean"]["accuracy"] - sa["mean"]["accuracy"], 6),
            "stderr": round(stderr, 6),
            "fpr_change": (round(sb["mean"]["fpr"] - sa["mean"]["fpr"], 6)
                           if _defined(sa["mean"]["fpr"]) and _defined(sb["mean"]["fpr"])
                           else None),
        })
    return sorted(found, key=lambda e: (FACTORS.index(e["factor"]), e["fixed"]))


def _factor_order(factor: str, value: str) -> tuple[int, str]:
    """The paper's direction of change first: baseline -> improved, train12 -> train60,
    adadelta -> adam."""
    first = {"model": "baseline", "train_set": "train12", "optimizer": "adadelta"}[factor]
    return (0 if value == first else 1, value)


def headline_metrics(path: Path, threshold: float, test_file: Path, test_sha: str,
                     ) -> dict[str, Any]:
    """A headline ``reports/metrics/<name>.json``, refused unless its provenance says it was
    scored as the ablation cells are here: at ``threshold``, on the bytes of ``test_file``."""
    if not path.is_file():
        raise QuadtravError(path, "missing (run `dvc repro evaluate`)")
    try:
        row = json.loads(path.read_text())
    except ValueError as exc:
        raise QuadtravError(path, f"cannot read metrics ({exc})") from exc
    made = row.get("provenance") if isinstance(row, dict) else None
    if not isinstance(made, dict):
        raise QuadtravError(path, "has no provenance (written by an older evaluate stage): "
                                  "run `dvc repro evaluate`")
    if made.get("threshold") != threshold:
        raise QuadtravError(path, f"scored at threshold {made.get('threshold')}, but the "
                                  f"ablation cells are scored at evaluate.threshold="
                                  f"{threshold}: run the evaluate stage with the same "
                                  "threshold")
    if made.get("test_sha256") != test_sha:
        raise QuadtravError(path, f"scored on test set {made.get('test_set')!r} of sha256 "
                                  f"{str(made.get('test_sha256'))[:12]}, but {test_file} has "
                                  f"sha256 {test_sha[:12]}: run `dvc repro evaluate`")
    return row


def trained_setup(path: Path, row: dict[str, Any]) -> dict[str, Any]:
    """What a headline CNN was trained with, from the checkpoint record in its metrics
    file's provenance: training set, filters, optimizer name and seed."""
    made = row["provenance"]
    try:
        info, architecture = made["info"], made["architecture"]
        return {"train_set": str(info["train_set"]),
                "filters": [int(f) for f in architecture["filters"]],
                "optimizer": str(info["optimizer"]), "seed": info["seed"]}
    except (KeyError, TypeError, ValueError) as exc:
        raise QuadtravError(path, f"provenance has no checkpoint record (no {exc}): run "
                                  "`dvc repro evaluate`") from exc


def cell_setup(cell: CellConfig, loaded: DictConfig) -> dict[str, Any]:
    """What an ablation cell trains with: its training set, its model's filters
    (``models.<model>``) and its optimizer's name (``optimizers.<optimizer>``)."""
    return {"train_set": cell.train_set,
            "filters": [int(f) for f in loaded.models[cell.model].filters],
            "optimizer": str(loaded.optimizers[cell.optimizer].name)}


def terrain_count(data_dir: Path, train_set: str) -> int:
    """How many terrains (heightmaps) a training set holds: the ``terrains`` its dataset
    file's metadata lists (read without loading the patches)."""
    path = data_dir / f"{train_set}.npz"
    if not path.is_file():
        raise QuadtravError(path, "no such dataset file, the training set of a headline "
                                  "model (run `dvc repro dataset`)")
    try:
        with np.load(path, allow_pickle=False) as archive:
            terrains = read_meta(archive).get("terrains")
    except Exception as exc:  # zipfile, numpy format, JSON and OS errors alike
        raise QuadtravError(path, f"cannot read dataset ({exc})") from exc
    if not isinstance(terrains, list) or not terrains:
        raise QuadtravError(path, "dataset metadata lists no terrains")
    return len(terrains)


def setup_differences(trained: dict[str, Any], expected: dict[str, Any]) -> list[str]:
    """Each way a headline model's training differs from its paper row's cell, in words."""
    what = {"train_set": "trained on", "filters": "filters", "optimizer": "optimizer"}
    return [f"{what[key]} {_setup_value(key, trained[key])}, not "
            f"{_setup_value(key, expected[key])}"
            for key in SETUP_KEYS if trained[key] != expected[key]]


def setup_text(setup: dict[str, Any], terrains: int) -> str:
    """``12 heightmaps (train12), 5-5-5, Adadelta, seed 0``."""
    return (f"{terrains} heightmap{'' if terrains == 1 else 's'} ({setup['train_set']}), "
            f"{_setup_value('filters', setup['filters'])}, "
            f"{_setup_value('optimizer', setup['optimizer'])}, seed {setup['seed']}")


def _setup_value(key: str, value: Any) -> str:
    if key == "filters":
        return "-".join(str(f) for f in value)
    if key == "optimizer":
        return OPTIMIZER_NAMES.get(value, value)
    return str(value)


def headline_setups(cfg: EvaluateConfig, ablation: AblationConfig, loaded: DictConfig,
                    headline: dict[str, dict[str, Any]], metrics_dir: Path, data_dir: Path,
                    ) -> dict[str, tuple[str, list[str]]]:
    """Per paper row with a headline model: the setup its checkpoint was trained with (in
    words), and how that differs from the setup of the row's cell (empty: it matches)."""
    setups = {}
    for name, paper in cfg.paper.items():
        if name not in headline:
            continue
        trained = trained_setup(metrics_dir / f"{name}.json", headline[name])
        setups[name] = (setup_text(trained, terrain_count(data_dir, trained["train_set"])),
                        setup_differences(trained,
                                          cell_setup(ablation.cells[paper.cell], loaded)))
    return setups


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        data_dir: Path = DATA_DIR, metrics_dir: Path = METRICS_DIR,
        ablation_dir: Path = ABLATION_DIR, cache_dir: Path = CACHE_DIR, report: Path = REPORT,
        figure: Path = FIGURE, summary_file: Path = SUMMARY,
        protocols_file: Path = PROTOCOLS, ceiling_file: Path = CEILING) -> dict[str, Any]:
    began = time.time()  # the stage's start, and its MLflow run's
    loaded = load_params(params, list(overrides or []))
    cfg = evaluate_config(loaded, params)
    ablation = ablation_config(loaded, params)
    for name, row in cfg.paper.items():
        if row.cell not in ablation.cells:
            raise QuadtravError(f"{params}: evaluate.paper.{name}.cell",
                                f"no ablation cell {row.cell!r}")
    test_file = data_dir / f"{cfg.test_set}.npz"
    test = load_set(test_file)
    test_sha = file_sha256(test_file)
    code_sha = code_sha256(STAGE_MODULE)
    headline = {name: headline_metrics(metrics_dir / f"{name}.json", cfg.threshold, test_file,
                                       test_sha)
                for name in [GEOMETRIC, *cfg.models]}
    setups = headline_setups(cfg, ablation, loaded, headline, metrics_dir, data_dir)

    per_seed: dict[str, dict[str, dict[str, Any]]] = {}
    summary: dict[str, Any] = {}
    for cell in ablation.cells:
        per_seed[cell] = {f"s{seed}": seed_results(cell, seed, ablation_dir, cache_dir, test,
                                                   test_file, test_sha, code_sha,
                                                   cfg.threshold)
                          for seed in ablation.seeds}
        summary[cell] = {"seeds": len(ablation.seeds),
                         **summarise(list(per_seed[cell].values()))}
    found = effects(ablation.cells, summary)
    text = report_markdown(cfg, ablation, headline, setups, summary, per_seed, found,
                           len(test), read_report(protocols_file), read_report(ceiling_file))
    from quadtrav.evaluate.figures import comparison_figure
    from quadtrav.figures import save_png

    differs = {name for name, (_, how) in setups.items() if how}
    save_png(comparison_figure(ablation.cells, per_seed, cfg.paper, headline, differs), figure)
    write_text(report, text)
    write_json(summary_file, {"cells": summary, "effects": found})
    with tracking.start_run("compare", params={"test_set": cfg.test_set,
                                               "seeds": ",".join(map(str, ablation.seeds))},
                            started=began):
        import mlflow

        mlflow.log_metrics({f"{cell}.{key}": value for cell, row in summary.items()
                            for key, value in (("accuracy_mean", row["mean"]["accuracy"]),
                                               ("accuracy_std", row["std"]["accuracy"]))
                            if _defined(value)})
        for path in (report, figure, summary_file):
            mlflow.log_artifact(str(path))
    print(f"compare: wrote {report}, {figure} and {summary_file}")
    return {"cells": summary, "effects": found}


def _defined(value: float | None) -> bool:
    return value is not None and bool(np.isfinite(value))


def _pct(value: float | None, digits: int = 1) -> str:
    return f"{100 * value:.{digits}f}%" if _defined(value) else "n/a"


def _num(value: float | None, spec: str = ".3f") -> str:
    return format(value, spec) if _defined(value) else "n/a"


def _interval(row: dict[str, Any], key: str) -> str:
    if row is None:
        return "n/a"
    ci = row["ci95"][key]
    return f"{_pct(row[key])} [{_pct(ci['low'])}, {_pct(ci['high'])}]"


def _our_setup(name: str, cell: str, setups: dict[str, tuple[str, list[str]]]) -> str:
    """A paper row's "our setup": the headline checkpoint's, and plainly where it is not
    the setup of the row's cell (and so not the paper's setup the row stands for)."""
    if name not in setups:
        return f"no headline model (`{name}` is not in evaluate.models)"
    text, differs = setups[name]
    if not differs:
        return text
    return (f"{text}; **not the paper's setup** (cell `{cell}`): "
            f"{'; '.join(differs)}")


def report_markdown(cfg: EvaluateConfig, ablation: AblationConfig,
                    headline: dict[str, dict[str, Any]],
                    setups: dict[str, tuple[str, list[str]]], summary: dict[str, Any],
                    per_seed: dict[str, dict[str, dict[str, Any]]],
                    found: list[dict[str, Any]], test_samples: int,
                    protocols: dict[str, Any] | None = None,
                    ceiling: dict[str, Any] | None = None) -> str:
    """The report: generated from the results only, every figure from the files above;
    each headline model's setup from its checkpoint's record (:func:`headline_setups`)."""
    seeds = ", ".join(str(s) for s in ablation.seeds)
    lines = [
        "# Comparison with the paper (Bonde 2025, Table 1)",
        "",
        "Generated by `dvc repro compare` (`python -m quadtrav.evaluate.compare`) from "
        "`reports/metrics/*.json` and the ablation grid; do not edit by hand.",
        "",
        f"Test set: `{cfg.test_set}`, {test_samples:,} labeled patches from held-out terrains "
        "(none of them in any training or validation set). Intervals are 95% bootstrap "
        "intervals over test terrains.",
        "",
        f"Every figure is at the threshold P(traversable) >= {cfg.threshold:g} on this test "
        "file (its sha256 checked against each headline metrics file's provenance). Our "
        "setup is what each headline checkpoint records it was trained with.",
        "",
        "![comparison](comparison.png)",
        "",
        "## The paper's table beside ours",
        "",
        "| model | paper: setup | paper accuracy | ours: headline model's setup | "
        "ours: headline model (full budget) | "
        f"ours: ablation cell, mean ± sd over seeds {seeds} | balanced acc. | AUC | FPR |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, paper in cfg.paper.items():
        row = headline.get(name)
        cell = summary[paper.cell]
        lines.append(
            f"| {name} | {paper.setup} | {_pct(paper.accuracy, 0)} | "
            f"{_our_setup(name, paper.cell, setups)} | {_interval(row, 'accuracy')} | "
            f"{_pct(cell['mean']['accuracy'])} ± {_pct(cell['std']['accuracy'])} | "
            f"{_interval(row, 'balanced_accuracy')} | {_num(row and row['auc'])} | "
            f"{_interval(row, 'fpr')} |")
    geo = headline[GEOMETRIC]
    lines += [
        f"| geometric | — | — | slope, step, roughness filters (ETH style), thresholds "
        f"fitted on `{geo['provenance'].get('fit_set')}` | {_interval(geo, 'accuracy')} | — | "
        f"{_interval(geo, 'balanced_accuracy')} | {_num(geo['auc'])} | {_interval(geo, 'fpr')} |",
        "",
        f"Majority-class accuracy on this test set: "
        f"{_pct(max(geo['traversable_share'], 1 - geo['traversable_share']))} "
        "(everything called traversable).",
        "",
    ]
    lines += protocols_section(protocols)
    lines += ceiling_section(ceiling, cfg.test_set)
    lines += [
        "## The ablation grid",
        "",
        f"Every cell trained with seeds {seeds} under one budget: {ablation.max_samples:,} "
        f"training samples in epochs of {ablation.epoch_samples:,}, whatever its training set, "
        "the best validation epoch kept. This budget is smaller than the headline models' "
        "(see `conf/ablation/default.yaml`), so a cell can score below the headline model of "
        "the same setup. Seconds to the best validation epoch are wall time on a shared machine: "
        "runs that trained beside other work took longer, so compare them with care.",
        "",
        "| cell | model | training set | optimizer | test accuracy | balanced acc. | AUC | "
        "FPR | val accuracy | s to best val |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, cell in ablation.cells.items():
        mean, std = summary[name]["mean"], summary[name]["std"]
        lines.append(
            f"| {name} | {cell.model} | {cell.train_set} | {cell.optimizer} | "
            f"{_pct(mean['accuracy'])} ± {_pct(std['accuracy'])} | "
            f"{_pct(mean['balanced_accuracy'])} ± {_pct(std['balanced_accuracy'])} | "
            f"{_num(mean['auc'])} ± {_num(std['auc'])} | {_pct(mean['fpr'])} ± "
            f"{_pct(std['fpr'])} | {_pct(mean['best_val_acc'])} ± {_pct(std['best_val_acc'])} | "
            f"{_num(mean['wall_s_to_best'], '.0f')} ± {_num(std['wall_s_to_best'], '.0f')} |")
    lines += [
        "",
        "## What each change is worth",
        "",
        "Pairs of cells that differ in one factor only; change in mean test accuracy (± its "
        "standard error from the seeds' spread) and in false-positive rate.",
        "",
        "| factor | change | with | test accuracy change | FPR change |",
        "|---|---|---|---|---|",
    ]
    for e in found:
        lines.append(f"| {e['factor']} | {e['from']} → {e['to']} | {e['fixed']} | "
                     f"{100 * e['accuracy_change']:+.1f} ± {100 * e['stderr']:.1f} points | "
                     f"{_num(e['fpr_change'] and 100 * e['fpr_change'], '+.1f')} points |")
    lines += ["", "## Per seed", "", "| cell | seed | test accuracy | AUC | FPR | val accuracy |",
              "|---|---|---|---|---|---|"]
    for name, seeds_rows in per_seed.items():
        for seed, r in seeds_rows.items():
            lines.append(f"| {name} | {seed} | {_pct(r['accuracy'])} | {_num(r['auc'])} | "
                         f"{_pct(r['fpr'])} | {_pct(r['best_val_acc'])} |")
    lines += ["", "## Per terrain family (headline models)", "",
              "| family | " + " | ".join(headline) + " |",
              "|---|" + "---|" * len(headline)]
    families = sorted(next(iter(headline.values()))["per_family"])
    for family in families:
        lines.append(f"| {family} | " + " | ".join(
            _pct(headline[n]["per_family"][family]["accuracy"]) for n in headline) + " |")
    return "\n".join(lines) + "\n"


def read_report(path: Path) -> dict[str, Any] | None:
    """A stage's JSON report, or None where that stage has not run (its section then says
    how to run it); an unreadable file is one error naming it."""
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise QuadtravError(path, f"cannot read ({exc})") from exc


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.evaluate.compare", __doc__, "evaluate.threshold=0.6", run, argv)


if __name__ == "__main__":
    main()
