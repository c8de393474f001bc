"""The ``ablation`` stage: train one cell of the ablation grid, every seed.

    python -m quadtrav.ablation --cell improved-train12-adam [--params params.yaml] [key=value ...]

A cell (``ablation.cells.<cell>``) is a model's architecture trained on a given set with a
given optimizer (``optimizers.<name>``), under the grid's common budget
(``ablation.max_samples`` in epochs of ``ablation.epoch_samples``); everything else is
``train`` as the headline models have it. For each seed in ``ablation.seeds`` it trains
through :func:`quadtrav.train.stage.train_model` and writes, under
``data/ablation/<cell>/``:

- ``s<seed>/best.ckpt`` and ``s<seed>/run.json`` (checkpoint, MLflow run id);
- ``s<seed>.json`` and ``s<seed>_curves.csv`` (training metrics and curves);
- ``s<seed>.config.json``: what the seed was trained from (:func:`fingerprint`): the exact
  config, the sha256 of the training and validation sets, the hash of the code.

A seed whose ``.config.json`` matches what it would be trained from now is not trained
again, so an interrupted stage (its folder persists) resumes with the next seed; new data
or changed code retrains every seed. The stage then writes
``reports/ablation/<cell>.json`` (DVC metrics): per seed, and mean and standard deviation,
the best validation accuracy, the epoch and wall seconds to it. Test-set figures come from
the ``compare`` stage, which evaluates every checkpoint here.

Each seed is one MLflow run ``ablation-<cell>-s<seed>``, tagged ``cell`` and ``ablation``.

Seeds train side by side, ``ablation.workers`` local processes (0: one per core) of one
torch thread each: a small CNN on two threads is far from twice as fast as on one
(``benchmarks/bench_side_by_side.py``), and every seed trains on one thread however many
run, so its weights do not depend on the worker count. With a Dask scheduler configured
(:func:`quadtrav.parallel.scheduler_address`) they run on that cluster's workers instead,
which log to this process's tracking store (on a cluster: a tracking server,
``MLFLOW_TRACKING_URI``, or a store on the filesystem they share).
"""

from __future__ import annotations

import json
import os
import signal
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from quadtrav import tracking
from quadtrav.ablation.config import ablation_config
from quadtrav.atomic import write_json
from quadtrav.config import load_params, run_stage_work, stage_parser
from quadtrav.errors import QuadtravError
from quadtrav.fingerprint import code_sha256, files_sha256
from quadtrav.parallel import Interrupted, available_cores, run_jobs, scheduler_address

STAGE_MODULE = "quadtrav.ablation.__main__"
DATA_DIR = Path("data/datasets")
OUT_DIR = Path("data/ablation")
REPORTS_DIR = Path("reports/ablation")
SUMMARY_KEYS = ("best_val_acc", "best_epoch", "wall_s_to_best", "wall_s")


def seed_config(params: Path, overrides: list[str], cell_name: str, seed: int
                ) -> tuple[Any, str]:
    """The whole config for one seed of a cell, and the cell's model key."""
    cfg = load_params(params, overrides)
    ablation = ablation_config(cfg, params)
    if cell_name not in ablation.cells:
        raise QuadtravError(f"{params}: ablation.cells", f"no cell {cell_name!r} (configured: "
                                                         f"{', '.join(ablation.cells)})")
    cell = ablation.cells[cell_name]
    model = cfg.models[cell.model]
    model.train_set = cell.train_set
    model.optimizer = OmegaConf.to_container(cfg.optimizers[cell.optimizer], resolve=True)
    cfg.train.merge_with({"seed": seed, "max_samples": ablation.max_samples,
                          "epoch_samples": ablation.epoch_samples,
                          "patience": ablation.patience, "num_threads": 1,
                          "progress_bar": False})
    return cfg, cell.model


def fingerprint(cfg: Any, model: str, data_dir: Path = DATA_DIR) -> dict[str, Any]:
    """What a seed's result depends on: its model's section and the trainer settings, the
    bytes of the training and validation sets it reads, and the code this command runs
    (:mod:`quadtrav.fingerprint`: the import closure dvc.yaml's deps list)."""
    # each node resolved where it sits: its interpolations (${dataset.patch.size}) point
    # into the whole config, which a new container holding only the node would not have
    config = {"model": OmegaConf.to_container(cfg.models[model], resolve=True),
              "train": OmegaConf.to_container(cfg.train, resolve=True)}
    sets = (cfg.models[model].train_set, cfg.train.val_set)
    return {**config, "data": files_sha256(data_dir / f"{name}.npz" for name in sets),
            "code": code_sha256(STAGE_MODULE)}


@dataclass(frozen=True)
class SeedJob:
    """One seed of a cell to train: its whole config, and absolute paths (a cluster's
    workers run elsewhere, on a filesystem they share)."""

    cell: str
    seed: int
    cfg: Any
    model: str
    params: Path
    data_dir: Path
    cell_dir: Path
    wanted: dict[str, Any]


def train_seed(job: SeedJob) -> int:
    """Train one seed and mark it complete (its ``.config.json``, written last)."""
    from quadtrav.train.stage import train_model

    config_file = job.cell_dir / f"s{job.seed}.config.json"
    config_file.unlink(missing_ok=True)
    train_model(job.cfg, job.model, job.params, str(job.params), name=f"s{job.seed}",
                run_label=f"ablation-{job.cell}-s{job.seed}",
                extra_tags={"ablation": "1", "cell": job.cell}, data_dir=job.data_dir,
                models_dir=job.cell_dir, reports_dir=job.cell_dir)
    write_json(config_file, job.wanted)
    return job.seed


def _train_seed_on_worker(job_and_store: tuple[SeedJob, str]) -> int:
    """:func:`train_seed` on a cluster's worker, logging to the client's tracking store."""
    job, store = job_and_store
    os.environ[tracking.ENV_URI] = store
    return train_seed(job)


def run(cell: str, params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        out_dir: Path = OUT_DIR, reports_dir: Path = REPORTS_DIR,
        data_dir: Path = DATA_DIR) -> dict[str, Any]:
    overrides = list(overrides or [])
    ablation = ablation_config(load_params(params, overrides), params)
    seeds = ablation.seeds
    cell_dir = out_dir / cell
    todo: list[SeedJob] = []
    for index, seed in enumerate(seeds, 1):
        cfg, model = seed_config(params, overrides, cell, seed)
        wanted = fingerprint(cfg, model, data_dir)
        if _done(cell_dir / f"s{seed}.config.json", cell_dir / f"s{seed}.json", wanted):
            print(f"ablation {cell}: seed {seed} ({index}/{len(seeds)}) done before, kept",
                  flush=True)
        else:
            todo.append(SeedJob(cell, seed, cfg, model, params.resolve(), data_dir.resolve(),
                                cell_dir.resolve(), wanted))
    scheduler = scheduler_address()
    workers = min(ablation.workers or available_cores(), max(len(todo), 1))
    if todo and (scheduler or workers > 1):
        where = scheduler or f"{workers} local processes of one torch thread each"
        print(f"ablation {cell}: seeds {', '.join(str(job.seed) for job in todo)} side by "
              f"side on {where}", flush=True)
        store = tracking.tracking_uri()
        tracking.open_store()  # here, before the workers would race to create its tables
        try:
            for seed in run_jobs(_train_seed_on_worker, [(job, store) for job in todo],
                                 workers, scheduler):
                print(f"ablation {cell}: seed {seed} done", flush=True)
        except Interrupted as stop:
            done = sum(_done(cell_dir / f"s{seed}.config.json", cell_dir / f"s{seed}.json",
                             fingerprint(*seed_config(params, overrides, cell, seed), data_dir))
                       for seed in seeds)  # on disk, once every worker has stopped
            print(f"ablation {cell}: stopped by {signal.Signals(stop.signum).name}: "
                  f"{done} of {len(seeds)} seeds done and "
                  "kept; `dvc repro` resumes the rest", file=sys.stderr)
            raise SystemExit(128 + stop.signum) from None
    else:  # one seed to train here, on one torch thread as side by side
        for job in todo:
            print(f"ablation {cell}: seed {job.seed} ({seeds.index(job.seed) + 1}/"
                  f"{len(seeds)})", flush=True)
            train_seed(job)
    results = {f"s{seed}": json.loads((cell_dir / f"s{seed}.json").read_text())
               for seed in seeds}
    summary = summarise(cell, results)
    write_json(reports_dir / f"{cell}.json", summary)
    mean = summary["mean"]
    print(f"ablation {cell}: best val acc {mean['best_val_acc']:.4f} "
          f"± {summary['std']['best_val_acc']:.4f} over {len(seeds)} seeds")
    return summary


def _done(config_file: Path, metrics_file: Path, wanted: dict[str, Any]) -> bool:
    if not (config_file.is_file() and metrics_file.is_file()):
        return False
    try:
        return json.loads(config_file.read_text()) == wanted
    except (OSError, ValueError):
        return False


def summarise(cell: str, results: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Per seed, mean and (sample) standard deviation of the headline training figures."""
    per_seed = {seed: {key: metrics[key] for key in SUMMARY_KEYS}
                for seed, metrics in results.items()}

    def spread(values: list[float]) -> float:
        return statistics.stdev(values) if len(values) > 1 else 0.0

    columns = {key: [float(row[key]) for row in per_seed.values()] for key in SUMMARY_KEYS}
    return {
        "cell": cell,
        "seeds": len(per_seed),
        "mean": {key: round(statistics.fmean(v), 6) for key, v in columns.items()},
        "std": {key: round(spread(v), 6) for key, v in columns.items()},
        "per_seed": per_seed,
    }


def main(argv: list[str] | None = None) -> None:
    parser = stage_parser("python -m quadtrav.ablation", __doc__, "ablation.seeds=[0]")
    parser.add_argument("--cell", required=True, help="a key of ablation.cells")
    args = parser.parse_args(argv)
    run_stage_work(lambda: run(args.cell, args.params, args.overrides))
