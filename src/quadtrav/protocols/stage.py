"""The ``protocols`` stage: the paper's two setups under four evaluation protocols, each
trained to its own plateau, with a memorizer beside them.

    python -m quadtrav.protocols [--params params.yaml] [key=value ...]

The paper does not say how its test set was drawn. Each setup of ``protocols.setups`` (an
ablation cell's architecture, training set and optimizer) is trained and scored under each
protocol of ``protocols.protocols`` (``conf/protocols/default.yaml`` describes them):
held-out terrains (the whole training set, validated on ``train.val_set``, scored on the
held-out ``evaluate.test_set``), held-out trajectories, a random patch split, and the patch
split with its test part also picking the check. Every run the stage trains follows one
budget rule, ``protocols.budget`` (:mod:`quadtrav.protocols.runs`): a check every
1/``checks_per_pass`` pass over its own training part, stopping once its own validation
accuracy has not improved for ``patience_passes``, at most ``max_passes``, each seed of
``protocols.seeds`` to its own plateau. A random patch split rewards memorising
near-copies, and memorising takes passes: a fixed small budget would understate it. With
``protocols.held_out_runs: headline`` (the pipeline's) the held-out-terrain rows are not
trained here: they are the train stage's runs of the same models, scored on test at their
best validation check (:mod:`quadtrav.protocols.headline`).

Beside the CNNs, on each protocol's own split, a **memorizer** that learns nothing
(:mod:`quadtrav.protocols.memory`): each test patch takes the label of its nearest training
patch of the same map in pose space (heading scaled in, ``protocols.memorizer``), and, on a
seeded subsample, of its nearest training patch by height content. And the **leakage** of
each split at every radius of ``protocols.leakage`` with the distribution of the
nearest-neighbour distance.

Trainings run side by side (``protocols.workers``, 0 = one per core), each in its own
process on one torch thread, or on a Dask cluster when one is named
(:func:`quadtrav.parallel.scheduler_address`). Writes ``reports/protocols.json`` (DVC
metrics: per setup and protocol, each seed's test accuracy with a 95% interval over test
terrains, AUC, FPR, the check it picked, its passes and training accuracy there; mean and
sd over seeds; the split's sizes, leakage and memorizer), ``reports/protocols/curves.csv``
(every check of every run: train, val and test accuracy against passes),
``reports/protocols.png`` (accuracy per protocol), ``reports/protocols/curves.png``
(accuracy against passes per setup and protocol) and ``reports/protocols/leakage.png``
(nearest training neighbour per test patch). Each run's result is kept in
``data/protocols/<setup>/<split>/s<seed>.result.json`` under a key of everything it was made
from, so an interrupted stage resumes with the runs it has not finished.
"""

from __future__ import annotations

import hashlib
import json
import signal
import sys
import time
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from quadtrav import tracking
from quadtrav.atomic import write_csv, write_json
from quadtrav.config import load_params, run_stage_work, stage_parser
from quadtrav.dataset.records import PatchSet
from quadtrav.evaluate.config import evaluate_config
from quadtrav.evaluate.stage import load_set
from quadtrav.fingerprint import file_sha256
from quadtrav.parallel import Interrupted, available_cores, run_jobs, scheduler_address
from quadtrav.protocols.config import PROTOCOLS, ProtocolsConfig, protocols_config
from quadtrav.protocols.headline import (
    HEADLINE,
    HeadlineJob,
    headline_job,
    headline_model,
    headline_run,
)
from quadtrav.protocols.memory import (
    distance_quantiles,
    leakage,
    memorizer_scores,
    nearest_by_content,
    nearest_by_pose,
)
from quadtrav.protocols.runs import (
    CURVE_COLUMNS,
    METRICS,
    SPLIT_OF,
    RunJob,
    kept_result,
    run_config,
    run_key,
    runs_code,
    split_parts,
    split_settings,
    train_run,
)

DATA_DIR = Path("data/datasets")
SECTION = "protocols"
"""The pipeline's section; a profile's (``protocols_long``) writes under its own name."""


@dataclass(frozen=True)
class Outputs:
    """Where a section's runs and reports go: the pipeline's ``protocols`` section writes
    ``data/protocols/``, ``reports/protocols.{json,png}`` and ``reports/protocols/``; a
    profile's section ``<name>`` writes ``data/<name>/`` and everything under
    ``reports/<name>/``."""

    runs: Path
    report: Path
    figure: Path
    curves: Path
    curves_figure: Path
    leakage_figure: Path

    @classmethod
    def of(cls, name: str = SECTION, data: Path = Path("data"),
           reports: Path = Path("reports")) -> Outputs:
        folder = reports / name
        if name == SECTION:
            return cls(data / name, reports / f"{name}.json", reports / f"{name}.png",
                       folder / "curves.csv", folder / "curves.png", folder / "leakage.png")
        return cls(data / name, folder / "protocols.json", folder / "protocols.png",
                   folder / "curves.csv", folder / "curves.png", folder / "leakage.png")


OUT_DIR = Outputs.of().runs
REPORT = Outputs.of().report
SUMMARY_KEYS = (*METRICS, "passes", "train_acc")


def summary(per_seed: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Mean and sample sd over seeds of each figure (None where a seed's is undefined, as
    the AUC of a one-class test split), and the mean interval bounds."""
    rows = list(per_seed.values())

    def column(key: str) -> np.ndarray:
        return np.array([np.nan if row[key] is None else row[key] for row in rows], float)

    def finite(value: float) -> float | None:
        return round(float(value), 6) if np.isfinite(value) else None

    bounds = np.array([[np.nan if b is None else b for b in row["accuracy_interval"]]
                       for row in rows], float)
    return {"mean": {k: finite(column(k).mean()) for k in SUMMARY_KEYS},
            "std": {k: finite(column(k).std(ddof=1)) if len(rows) > 1 else 0.0
                    for k in SUMMARY_KEYS},
            "accuracy_interval": [finite(v) for v in bounds.mean(axis=0)],
            "test_samples": rows[0]["samples"],
            "test_traversable_share": rows[0]["traversable_share"]}


def part_hashes(split: str, files: dict[str, Path], cfg: ProtocolsConfig) -> dict[str, str]:
    """The sha256 of what each side of a split is: the set files for ``terrains``, else the
    training set's bytes and the split's settings."""
    if split == "terrains":
        return {side: file_sha256(path) for side, path in files.items()}
    cut = hashlib.sha256(json.dumps([file_sha256(files["train"]),
                                     split_settings(split, cfg)]).encode()).hexdigest()
    return {side: f"{cut}:{side}" for side in ("train", "val", "test")}


def memory_report(parts: dict[str, PatchSet], cfg: ProtocolsConfig, seed: list[int]
                  ) -> dict[str, Any]:
    """Leakage at every radius, the nearest-neighbour distances and both memorizers on one
    split (:mod:`quadtrav.protocols.memory`)."""
    train, test = parts["train"], parts["test"]
    leak = cfg.leakage
    row, distance = nearest_by_pose(train, test, cfg.memorizer.metres_per_degree)
    queries = np.random.default_rng(seed).choice(
        len(test), min(cfg.memorizer.content_queries, len(test)), replace=False)
    content = {}
    if len(queries):
        queries = np.sort(queries)
        nearest = nearest_by_content(train, test.patches[queries])
        content = {**memorizer_scores(train.label, test.label[queries], nearest),
                   "queries": int(len(queries))}
    shares = leakage(train, test, leak.radii_m, leak.yaw_deg)
    return {"leakage": {"radii_m": shares, "yaw_deg": leak.yaw_deg,
                        "reference_m": leak.reference_m,
                        "at_reference": round(shares[f"{leak.reference_m:g}"], 6)},
            "nearest_m": distance_quantiles(distance),
            "memorizer": {"pose": memorizer_scores(train.label, test.label, row),
                          "content": content,
                          "metres_per_degree": cfg.memorizer.metres_per_degree},
            "_distance": distance}


Job = RunJob | HeadlineJob


def _run_on_worker(job: Job, cfg: ProtocolsConfig, threshold: float,
                   protocols: list[str]) -> tuple[Job, dict[str, Any]]:
    """One run in a worker process (a headline row scored on one torch thread); the
    worker's stdout as it was afterwards (the run prefixes its lines with its name, and
    the worker's next run has another)."""
    if isinstance(job, HeadlineJob):
        return job, headline_run(job, cfg, threshold, num_threads=1)
    stdout = sys.stdout
    try:
        return job, train_run(job, cfg, threshold, protocols, side_by_side=True)
    finally:
        sys.stdout = stdout


def _cost(job: Job, sizes: dict[tuple[str, str], int], weights: dict[str, int]) -> int:
    """A run's rough cost, to start the longest first: training patches x network width
    (a headline row trains nothing: last)."""
    if isinstance(job, HeadlineJob):
        return 0
    return sizes[(job.setup, job.split)] * weights[job.setup]


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        data_dir: Path = DATA_DIR, name: str = SECTION,
        outputs: Outputs | None = None) -> dict[str, Any]:
    """Train, score and report every run of section ``name`` of ``params``."""
    began = time.time()
    out = outputs or Outputs.of(name)
    out_dir = out.runs
    overrides = list(overrides or [])
    loaded = load_params(params, overrides)
    cfg, ablation = protocols_config(loaded, params, name)
    evaluate = evaluate_config(loaded, params)
    threshold = evaluate.threshold
    val_file = data_dir / f"{loaded.train.val_set}.npz"
    test_file = data_dir / f"{evaluate.test_set}.npz"
    held_out = "terrains" in cfg.protocols
    val = load_set(val_file) if held_out else None
    test = load_set(test_file) if held_out else None
    workers = cfg.workers or available_cores()
    threads = 1 if workers > 1 else int(loaded.train.num_threads)
    store = tracking.tracking_uri()
    tracking.open_store()  # here, before side-by-side workers would race to create its tables
    code = runs_code()
    splits = list(dict.fromkeys(SPLIT_OF[p] for p in cfg.protocols))
    headline_models = ({setup: headline_model(params, overrides, loaded, setup, cell, cfg,
                                              name) for setup, cell in cfg.setups.items()}
                       if held_out and cfg.held_out_runs == HEADLINE else {})
    jobs: list[Job] = []
    results, memory, sizes, weights, sets = {}, {}, {}, {}, {}
    for index, (setup, cell_name) in enumerate(cfg.setups.items()):
        cell = ablation.cells[cell_name]
        source_file = data_dir / f"{cell.train_set}.npz"
        source = load_set(source_file)
        sets[setup] = (cell_name, cell.train_set, len(source.meta["terrains"]))
        weights[setup] = int(sum(loaded.models[cell.model].filters))
        for split in splits:
            parts = split_parts(split, source, cfg, val, test)
            sizes[(setup, split)] = len(parts["train"])
            memory[(setup, split)] = memory_report(parts, cfg, [cfg.seed, index,
                                                                PROTOCOLS.index(split)])
            files = ({"train": source_file, "val": val_file, "test": test_file}
                     if split == "terrains" else {"train": source_file})
            hashes = part_hashes(split, files, cfg)
            if split == "terrains" and setup in headline_models:
                reused = headline_job(setup, cell_name, headline_models[setup], loaded,
                                      source_file, len(source), test_file, hashes, cfg,
                                      threshold, out_dir)
                kept = kept_result(reused)
                if kept is None:
                    jobs.append(reused)
                else:
                    print(f"protocols {reused.name}: done before, kept", flush=True)
                    results[(setup, split, reused.seed)] = kept
                continue
            for seed in cfg.seeds:
                config, model = run_config(params, overrides, cell_name, seed,
                                           len(parts["train"]), cfg.budget, threads,
                                           progress=workers == 1)
                resolved = OmegaConf.to_container(config, resolve=True)
                assert isinstance(resolved, dict)
                job = RunJob(setup, cell_name, split, seed, model, resolved, str(params),
                             str(source_file.resolve()),
                             str(val_file.resolve()) if split == "terrains" else None,
                             str(test_file.resolve()) if split == "terrains" else None,
                             str(out_dir.resolve()),
                             run_key(split, config, model, hashes, cfg, threshold, code),
                             store)
                kept = kept_result(job)
                if kept is None:
                    jobs.append(job)
                else:
                    print(f"protocols {job.name}: done before, kept", flush=True)
                    results[(setup, split, seed)] = kept
    jobs.sort(key=lambda job: -_cost(job, sizes, weights))
    total = len(jobs) + len(results)
    headline = sum(isinstance(job, HeadlineJob) for job in jobs)
    print(f"protocols: {total} runs ({len(cfg.setups)} setups x {len(splits)} splits x "
          f"{len(cfg.seeds)} seeds), {len(results)} done before, {len(jobs) - headline} to "
          "train " + (f"side by side on {workers} processes of one torch thread each"
                      if workers > 1 else "one after another")
          + "; each to its own plateau (a check every "
          f"1/{cfg.budget.checks_per_pass} pass, patience {cfg.budget.patience_passes:g} "
          f"passes, at most {cfg.budget.max_passes:g})"
          + (f"; {headline} held-out-terrain rows from the train stage's runs, scored"
             if headline else ""), flush=True)
    scheduler = scheduler_address()
    try:
        if jobs and (workers > 1 or scheduler):
            work = partial(_run_on_worker, cfg=cfg, threshold=threshold,
                           protocols=list(cfg.protocols))
            for job, result in run_jobs(work, jobs, workers, scheduler):
                results[(job.setup, job.split, job.seed)] = result
        else:
            for job in jobs:
                results[(job.setup, job.split, job.seed)] = (
                    headline_run(job, cfg, threshold) if isinstance(job, HeadlineJob)
                    else train_run(job, cfg, threshold, list(cfg.protocols),
                                   side_by_side=False))
    except Interrupted as stop:
        # on disk, once every worker has stopped
        done = total - len(jobs) + sum(kept_result(job) is not None for job in jobs)
        print(f"{name}: stopped by {signal.Signals(stop.signum).name}: {done} of {total} "
              f"runs done and kept in {out_dir}/; `dvc repro` resumes the rest",
              file=sys.stderr)
        raise SystemExit(128 + stop.signum) from None

    result = assemble(cfg, sets, results, memory, evaluate, splits)
    write_json(out.report, result)
    write_csv(out.curves, CURVE_COLUMNS, curve_rows(results))
    from quadtrav.figures import save_png
    from quadtrav.protocols.report import curves_figure, leakage_figure, protocols_figure

    save_png(protocols_figure(result), out.figure)
    save_png(curves_figure(result, results), out.curves_figure)
    save_png(leakage_figure(result, {k: v["_distance"] for k, v in memory.items()}),
             out.leakage_figure)
    with tracking.start_run(name, params={"setups": json.dumps(cfg.setups),
                                                 "seeds": json.dumps(cfg.seeds),
                                                 "budget": json.dumps(cfg.budget.__dict__),
                                                 "seed": cfg.seed}, started=began):
        import mlflow

        mlflow.log_metrics({f"{setup}.{protocol}.{key}": value
                            for setup, entry in result["setups"].items()
                            for protocol, row in entry["protocols"].items()
                            for key, value in (
                                ("accuracy_mean", row["mean"]["accuracy"]),
                                ("passes_mean", row["mean"]["passes"]),
                                ("leakage", row["leakage"]["at_reference"]),
                                ("memorizer_accuracy", row["memorizer"]["pose"]["accuracy"]))
                            if value is not None})
        for path in (out.report, out.figure, out.curves, out.curves_figure,
                     out.leakage_figure):
            mlflow.log_artifact(str(path))
    from quadtrav.protocols.report import protocols_summary

    print(protocols_summary(result))
    return result


def assemble(cfg: ProtocolsConfig, sets: dict[str, tuple[str, str, int]],
             results: dict[tuple[str, str, int], dict[str, Any]],
             memory: dict[tuple[str, str], dict[str, Any]], evaluate: Any,
             splits: list[str]) -> dict[str, Any]:
    """The report: per setup and protocol, every seed's scores at its pick, their summary,
    and the split's sizes, leakage and memorizer. ``training_wall_s`` is what this stage
    trained; ``reused_wall_s`` the train stage's runs it took for the terrains rows."""
    setups: dict[str, Any] = {}
    for setup, (cell, train_set, terrains) in sets.items():
        entries = {}
        for protocol in cfg.protocols:
            split = SPLIT_OF[protocol]
            runs = {seed: results[(setup, split, seed)] for seed in cfg.seeds}
            first = runs[cfg.seeds[0]]
            per_seed = {f"s{seed}": {**run["scores"][protocol],
                                     "checks_run": run["checks_run"],
                                     "stopped_early": run["stopped_early"],
                                     "wall_s": run["wall_s"],
                                     "trained_by": run.get("trained_by", "protocols")}
                        for seed, run in runs.items()}
            mem = {k: v for k, v in memory[(setup, split)].items() if not k.startswith("_")}
            entries[protocol] = {
                "split": split, "train_samples": first["train_samples"],
                "val_samples": first["val_samples"], "test_terrains": first["test_terrains"],
                **mem, "per_seed": per_seed, **summary(per_seed)}
        wall = {split: round(sum(results[(setup, split, seed)]["wall_s"]
                                 for seed in cfg.seeds), 1) for split in splits}
        setups[setup] = {"cell": cell, "train_set": train_set, "train_terrains": terrains,
                         "training_wall_s": wall,
                         "protocols": {p: entries[p] for p in PROTOCOLS if p in entries}}
    return {"setups": setups, "paper": {name: row.accuracy for name, row in
                                        evaluate.paper.items()},
            "seeds": list(cfg.seeds), "budget": dict(cfg.budget.__dict__),
            "threshold": evaluate.threshold,
            "training_wall_s": round(sum(run["wall_s"] for run in results.values()
                                         if "trained_by" not in run), 1),
            "reused_wall_s": round(sum(run["wall_s"] for run in results.values()
                                       if "trained_by" in run), 1)}


def curve_rows(results: dict[tuple[str, str, int], dict[str, Any]]) -> list[list[Any]]:
    """Every check of every run, in :data:`CURVE_COLUMNS` order."""
    return [[setup, split, seed, *(row[c] for c in CURVE_COLUMNS[3:])]
            for (setup, split, seed), run in sorted(results.items())
            for row in run["rows"]]


def main(argv: list[str] | None = None) -> None:
    parser = stage_parser("python -m quadtrav.protocols", __doc__,
                          "protocols.setups={baseline: baseline-train12-adadelta}")
    parser.add_argument("--section", default=SECTION,
                        help="the section of params to run (default: protocols; the long "
                             "curves' profile: protocols_long), its outputs named after it")
    args = parser.parse_args(argv)
    run_stage_work(lambda: run(args.params, args.overrides, name=args.section))
