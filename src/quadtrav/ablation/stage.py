"""The ``ablation`` stage: train every cell of the ablation grid, every seed, side by side.

    python -m quadtrav.ablation [--cell CELL ...] [--params params.yaml] [key=value ...]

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
the best validation accuracy, the epoch and wall seconds to it. Each seed is also scored on
the test set (``evaluate.test_set``) in the worker that trained it, the scores kept beside
its checkpoint (:mod:`quadtrav.evaluate.scores`); the ``compare`` stage reads them for the
test-set figures. Nothing here chooses by them.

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

TRAINER_MODULE = "quadtrav.train.stage"
"""The trainer: the root of the code a training's key hashes. Not this stage's own code, so
a change to how the grid is run leaves every trained seed valid; a change to what trains
(the model, the data module, the trainer) retrains."""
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
    """What a training depends on, and nothing else: its model's section and the trainer
    settings, the bytes of the training and validation sets it reads, and the trainer's
    code (:data:`TRAINER_MODULE`'s import closure, :mod:`quadtrav.fingerprint`), not the
    code of the stage that asked for it. Any stage holding a training with this key holds
    the same run (the experiment stage reuses the ablation's seeds by it)."""
    # each node resolved where it sits: its interpolations (${dataset.patch.size}) point
    # into the whole config, which a new container holding only the node would not have
    config = {"model": OmegaConf.to_container(cfg.models[model], resolve=True),
              "train": OmegaConf.to_container(cfg.train, resolve=True)}
    sets = (cfg.models[model].train_set, cfg.train.val_set)
    return {**config, "data": files_sha256(data_dir / f"{name}.npz" for name in sets),
            "code": code_sha256(TRAINER_MODULE)}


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
    test_file: Path | None = None
    """The test set to score the trained checkpoint on (kept beside it for ``compare``)."""


def train_seed(job: SeedJob) -> tuple[str, int]:
    """Train one seed, score it on the test set (kept beside its checkpoint, read by
    ``compare``; nothing here chooses by it) and mark it complete (its ``.config.json``,
    written last)."""
    from quadtrav.evaluate.scores import score_and_keep
    from quadtrav.train.stage import train_model

    config_file = job.cell_dir / f"s{job.seed}.config.json"
    config_file.unlink(missing_ok=True)
    train_model(job.cfg, job.model, job.params, str(job.params), name=f"s{job.seed}",
                run_label=f"ablation-{job.cell}-s{job.seed}",
                extra_tags={"ablation": "1", "cell": job.cell}, data_dir=job.data_dir,
                models_dir=job.cell_dir, reports_dir=job.cell_dir)
    if job.test_file is not None and job.test_file.is_file():
        score_and_keep(job.cell_dir / f"s{job.seed}" / "best.ckpt", job.test_file)
    write_json(config_file, job.wanted)
    return job.cell, job.seed


def _train_seed_on_worker(job_and_store: tuple[SeedJob, str]) -> tuple[str, int]:
    """:func:`train_seed` in a worker process (local or a cluster's), logging to the
    parent's tracking store."""
    job, store = job_and_store
    os.environ[tracking.ENV_URI] = store
    return train_seed(job)


def run(cells: list[str] | None = None, params: Path = Path("params.yaml"),
        overrides: list[str] | None = None, out_dir: Path = OUT_DIR,
        reports_dir: Path = REPORTS_DIR, data_dir: Path = DATA_DIR) -> dict[str, Any]:
    """Train every seed of ``cells`` (default: every cell of ``ablation.cells``) that is not
    done, all side by side, then write each cell's report; returns cell -> summary."""
    overrides = list(overrides or [])
    loaded = load_params(params, overrides)
    ablation = ablation_config(loaded, params)
    cells = list(ablation.cells) if cells is None else list(cells)
    test_set = OmegaConf.select(loaded, "evaluate.test_set")
    test_file = (data_dir / f"{test_set}.npz").resolve() if test_set else None
    seeds = ablation.seeds
    todo: list[SeedJob] = []
    wanted: dict[tuple[str, int], dict[str, Any]] = {}
    for cell in cells:
        for seed in seeds:
            cfg, model = seed_config(params, overrides, cell, seed)
            wanted[(cell, seed)] = fingerprint(cfg, model, data_dir)
            if _done(out_dir / cell, seed, wanted[(cell, seed)]):
                print(f"ablation {cell}: seed {seed} done before, kept", flush=True)
            else:
                todo.append(SeedJob(cell, seed, cfg, model, params.resolve(),
                                    data_dir.resolve(), (out_dir / cell).resolve(),
                                    wanted[(cell, seed)], test_file))
    # the longest first, so that the last to finish is a short one (wide networks on the
    # largest sets first): the cores stay busy to the end
    todo.sort(key=lambda job: (-_width(job), -_set_size(job, data_dir), job.cell, job.seed))
    scheduler = scheduler_address()
    workers = min(ablation.workers or available_cores(), max(len(todo), 1))
    total = len(cells) * len(seeds)
    where = scheduler or (f"{workers} local processes of one torch thread each" if workers > 1
                          else "this process, one torch thread")
    print(f"ablation: {total} trainings ({len(cells)} cells x {len(seeds)} seeds), "
          f"{total - len(todo)} done before, {len(todo)} to train on {where}", flush=True)
    store = tracking.tracking_uri()
    tracking.open_store()  # here, before the workers would race to create its tables
    try:
        if todo and (scheduler or workers > 1):
            for cell, seed in run_jobs(_train_seed_on_worker, [(job, store) for job in todo],
                                       workers, scheduler):
                print(f"ablation {cell}: seed {seed} done", flush=True)
        else:
            for job in todo:
                print(f"ablation {job.cell}: seed {job.seed}", flush=True)
                train_seed(job)
    except (Interrupted, KeyboardInterrupt) as stop:
        signum = stop.signum if isinstance(stop, Interrupted) else signal.SIGINT
        done = sum(_done(out_dir / cell, seed, wanted[(cell, seed)])
                   for cell in cells for seed in seeds)  # on disk, once the workers stopped
        print(f"ablation: stopped by {signal.Signals(signum).name}: {done} of {total} "
              "trainings done and kept; `dvc repro` resumes the rest", file=sys.stderr)
        raise SystemExit(128 + signum) from None
    summaries = {}
    for cell in cells:
        cell_dir = out_dir / cell
        results = {f"s{seed}": json.loads((cell_dir / f"s{seed}.json").read_text())
                   for seed in seeds}
        summaries[cell] = summary = summarise(cell, results)
        write_json(reports_dir / f"{cell}.json", summary)
        mean = summary["mean"]
        print(f"ablation {cell}: best val acc {mean['best_val_acc']:.4f} "
              f"± {summary['std']['best_val_acc']:.4f} over {len(seeds)} seeds")
    return summaries


def _width(job: SeedJob) -> int:
    return int(sum(job.cfg.models[job.model].filters))


def _set_size(job: SeedJob, data_dir: Path) -> int:
    """The training set's size on disk: a cheap proxy for its patch count."""
    path = data_dir / f"{job.cfg.models[job.model].train_set}.npz"
    return path.stat().st_size if path.is_file() else 0


def _done(cell_dir: Path, seed: int, wanted: dict[str, Any]) -> bool:
    """Whether the seed's training is complete and was trained from ``wanted``."""
    config_file, metrics_file = cell_dir / f"s{seed}.config.json", cell_dir / f"s{seed}.json"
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
    parser.add_argument("--cell", action="append", dest="cells", metavar="CELL",
                        help="a key of ablation.cells, repeatable (default: every cell)")
    args = parser.parse_args(argv)
    run_stage_work(lambda: run(args.cells, args.params, args.overrides))
