"""The ``train`` stage: train one configured CNN on its training set.

    python -m quadtrav.train --model baseline [--params params.yaml] [key=value ...]
    python -m quadtrav.train --model improved optimizer@models.improved.optimizer=sgd

Reads ``models.<model>`` and ``train`` from params.yaml (with ``key=value`` overrides).
Given a Hydra group override (e.g. the optimizer switch above), it composes ``conf/`` with
all the overrides instead, as ``quadtrav params`` would, and leaves params.yaml alone: that
is the way to try a variant standalone (:func:`quadtrav.config.load_config`).

Trains on ``data/datasets/<train_set>.npz``, validates each epoch on
``data/datasets/<val_set>.npz`` (other terrains), seeded and deterministic, with early
stopping on validation accuracy, for at most ``min(max_epochs, ceil(max_samples / training
patches per epoch))`` epochs. Writes, once training is over (an interrupted run leaves the previous
outputs as they were):

- ``data/models/<model>/best.ckpt``: the epoch with the best validation accuracy (see
  :mod:`quadtrav.train.checkpoint`), and ``run.json``: the id of its MLflow run (where
  the evaluate stage logs the test metrics);
- ``reports/train/<model>.json``: DVC metrics (best validation accuracy and loss, its
  epoch, epochs run, wall seconds to the best epoch and in all, training samples/s,
  samples, parameters);
- ``reports/train/<model>_curves.csv``: per epoch, train and validation loss and accuracy
  (a DVC plot).

One MLflow run, ``train-<model>-<optimizer>-s<seed>``: the whole resolved config as params
(and the trained model's own section again as ``model.*``, so runs of different models line
up), tags (git commit, model, optimizer, seed, sets, sha256 of the dataset files), the
per-epoch metrics (step = epoch), the summary metrics and, as artifacts, the checkpoint,
the curves and the metrics file.
"""

from __future__ import annotations

import hashlib
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig, OmegaConf

from quadtrav import tracking
from quadtrav.atomic import write_csv, write_json
from quadtrav.config import as_dict, flatten, load_config, run_stage_work, stage_parser
from quadtrav.errors import QuadtravError
from quadtrav.fingerprint import file_sha256
from quadtrav.train.config import ModelConfig, TrainConfig, model_config, train_config

if TYPE_CHECKING:
    from quadtrav.train.patches import PatchTensors

DATA_DIR = Path("data/datasets")
MODELS_DIR = Path("data/models")
REPORTS_DIR = Path("reports/train")
CURVE_COLUMNS = ("epoch", "train_loss", "train_acc", "val_loss", "val_acc")


def run_name(model: str, cfg: ModelConfig, train: TrainConfig) -> str:
    return f"train-{model}-{cfg.optimizer.name}-s{train.seed}"


def run(model: str, params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        data_dir: Path = DATA_DIR, models_dir: Path = MODELS_DIR,
        reports_dir: Path = REPORTS_DIR) -> dict[str, Any]:
    """Train ``models.<model>``; write checkpoint, metrics and curves; return the metrics."""
    loaded, source = load_config(params, list(overrides or []))
    where = params if source == str(params) else "conf"
    return train_model(loaded, model, where, source, data_dir=data_dir,
                       models_dir=models_dir, reports_dir=reports_dir)


@dataclass
class TrainingData:
    """Training and validation patches already in memory, with the sha256 of what each was
    cut from (the run's tags); the model's ``train_set`` and ``train.val_set`` name them."""

    train: PatchTensors
    val: PatchTensors
    hashes: dict[str, str]
    """``train`` and ``val``."""


def train_model(loaded: DictConfig, model: str, where: str | Path, source: str, *,
                name: str | None = None, run_label: str | None = None,
                extra_tags: dict[str, str] | None = None, data_dir: Path = DATA_DIR,
                models_dir: Path = MODELS_DIR, reports_dir: Path = REPORTS_DIR,
                experiment: str = tracking.DEFAULT_EXPERIMENT,
                data: TrainingData | None = None,
                callbacks: list[Any] | None = None) -> dict[str, Any]:
    """Train ``models.<model>`` of an already loaded config.

    Outputs are named ``name`` (default: the model): ``<models_dir>/<name>/best.ckpt`` and
    ``run.json`` (its MLflow run id), ``<reports_dir>/<name>.json`` and ``_curves.csv``;
    the MLflow run is ``run_label`` (default :func:`run_name`) in the MLflow experiment
    ``experiment``, tagged with ``extra_tags`` besides the usual ones (they win). The
    ablation grid and the experiment workflow train through this. ``data`` gives the
    patches instead of ``<data_dir>/<set>.npz`` (the evaluation protocols' splits), and
    ``callbacks`` are Lightning callbacks added to the trainer's own.
    """
    name = name or model
    cfg = model_config(loaded, model, where)
    train = train_config(loaded, where)
    if train.val_set == cfg.train_set:
        raise QuadtravError(f"{where}: train.val_set", f"'{train.val_set}' is also the training "
                            f"set of models.{model}; validate on other terrains")

    import torch

    if train.num_threads:
        torch.set_num_threads(train.num_threads)

    if data is None:
        from quadtrav.train.patches import load_patches

        size_key = f"models.{model}.patch_size"
        train_file = data_dir / f"{cfg.train_set}.npz"
        val_file = data_dir / f"{train.val_set}.npz"
        # every data fault fails here, before Lightning is imported or a run is opened
        data = TrainingData(load_patches(train_file, cfg.patch_size, size_key),
                            load_patches(val_file, cfg.patch_size, size_key),
                            {"train": file_sha256(train_file), "val": file_sha256(val_file)})
    train_data, val_data, hashes = data.train, data.val, data.hashes
    n_train, n_val = len(train_data), len(val_data)
    epochs = train.epochs_for(n_train)
    per_epoch = train.samples_per_epoch(n_train)
    print(f"train {model}: config from {source}; {n_train} training patches "
          f"({cfg.train_set}, {train_data.traversable_share:.0%} traversable), "
          f"{n_val} validation ({train.val_set}); up to {epochs} epochs of {per_epoch}, "
          f"optimizer {cfg.optimizer.name} ({train.schedule} rate), {train.target} targets"
          f"{', mirrored' if train.mirror else ''}, seed {train.seed}", flush=True)

    import lightning as L
    from lightning.pytorch.callbacks import EarlyStopping
    from lightning.pytorch.loggers import MLFlowLogger

    from quadtrav.train.callbacks import EpochRecorder
    from quadtrav.train.checkpoint import save_checkpoint
    from quadtrav.train.data import PatchDataModule
    from quadtrav.train.model import build_cnn, parameter_count
    from quadtrav.train.module import TraversabilityModule

    use_cuda = torch.cuda.is_available() and train.accelerator in ("auto", "gpu", "cuda")
    datamodule = PatchDataModule(train_data, val_data, train.batch_size, train.seed,
                                 num_workers=train.num_workers, pin_memory=use_cuda,
                                 epoch_samples=train.epoch_samples, target=train.target,
                                 mirror=train.mirror)
    L.seed_everything(train.seed, workers=True, verbose=False)
    net = build_cnn(cfg.architecture())
    module = TraversabilityModule(net, cfg.optimizer, train.schedule)
    recorder = EpochRecorder(epochs)

    resolved = OmegaConf.to_container(loaded, resolve=True)
    assert isinstance(resolved, dict)
    mlflow_params = {**flatten(resolved), **flatten({"model": as_dict(cfg)})}
    tags = {
        "model": model, "optimizer": cfg.optimizer.name, "seed": str(train.seed),
        "train_set": cfg.train_set, "val_set": train.val_set,
        "train_sha256": hashes["train"], "val_sha256": hashes["val"],
        "dataset_hash": hashlib.sha256(f"{hashes['train']}:{hashes['val']}".encode())
        .hexdigest(),
        **(extra_tags or {}),
    }
    with tracking.start_run("train", run_name=run_label or run_name(model, cfg, train),
                            params=mlflow_params, tags=tags,
                            experiment=experiment) as mlflow_run:
        logger = MLFlowLogger(experiment_name=experiment,
                              tracking_uri=tracking.tracking_uri(),
                              run_id=mlflow_run.info.run_id, log_model=False)
        trainer = L.Trainer(
            max_epochs=epochs, accelerator=train.accelerator, devices=1,
            deterministic=train.deterministic, logger=logger,
            callbacks=[EarlyStopping("val_acc", mode="max", patience=train.patience), recorder,
                       *(callbacks or [])],
            enable_checkpointing=False, num_sanity_val_steps=0,
            enable_progress_bar=train.progress_bar, enable_model_summary=train.progress_bar,
            default_root_dir=str(models_dir / name),
        )
        with warnings.catch_warnings():
            # num_workers=0 is deliberate: on a few cores, loader processes would take cores
            # from the model; batches are one indexing call (see quadtrav.train.data).
            warnings.filterwarnings("ignore", ".*does not have many workers.*")
            # per-epoch metrics go to MLflow from EpochRecorder; nothing is logged per step
            warnings.filterwarnings("ignore", ".*smaller than the logging interval.*")
            trainer.fit(module, datamodule=datamodule)
        if recorder.best is None:
            raise QuadtravError(f"{where}: models.{model}", "training ran no epoch")

        best = recorder.best
        checkpoint = save_checkpoint(models_dir / name / "best.ckpt", net, best["state_dict"], {
            "model": model, "optimizer": cfg.optimizer.name, "seed": train.seed,
            "train_set": cfg.train_set, "val_set": train.val_set, "epoch": best["epoch"],
            "val_acc": best["val_acc"], "patch": train_data.geometry,
        })
        metrics = {
            "best_val_acc": round(best["val_acc"], 6),
            "best_val_loss": round(best["val_loss"], 6),
            "best_epoch": best["epoch"],
            "epochs_run": len(recorder.rows),
            "max_epochs": epochs,
            "stopped_early": int(len(recorder.rows) < epochs),
            "wall_s_to_best": round(best["wall_s"], 2),
            "wall_s": round(recorder.wall_s, 2),
            "train_samples_per_s": round(recorder.train_samples_per_s, 1),
            "train_samples": n_train,
            "val_samples": n_val,
            "parameters": parameter_count(net),
        }
        write_json(models_dir / name / "run.json", {"run_id": mlflow_run.info.run_id})
        metrics_file = reports_dir / f"{name}.json"
        curves_file = reports_dir / f"{name}_curves.csv"
        write_curves_csv(curves_file, recorder.rows)
        write_json(metrics_file, metrics)

        import mlflow

        mlflow.log_metrics({key: float(value) for key, value in metrics.items()})
        mlflow.log_metric("epochs_to_best", best["epoch"])
        mlflow.log_artifact(str(checkpoint), artifact_path="checkpoint")
        mlflow.log_artifact(str(curves_file))
        mlflow.log_artifact(str(metrics_file))
    print(f"train {name}: best val acc {best['val_acc']:.4f} at epoch {best['epoch']} of "
          f"{len(recorder.rows)} ({best['wall_s']:.0f} s of {recorder.wall_s:.0f} s, "
          f"{recorder.train_samples_per_s:.0f} samples/s) -> {checkpoint}, {metrics_file}")
    return metrics


def write_curves_csv(path: Path, rows: list[dict[str, float]]) -> None:
    write_csv(path, CURVE_COLUMNS, ([row["epoch"]] + [f"{row[key]:.6f}" for key in
                                                      CURVE_COLUMNS[1:]] for row in rows))


def main(argv: list[str] | None = None) -> None:
    parser = stage_parser("python -m quadtrav.train", __doc__,
                          "train.seed=1, or a Hydra group override such as "
                          "optimizer@models.improved.optimizer=sgd")
    parser.add_argument("--model", required=True, help="a key of models: in params.yaml")
    args = parser.parse_args(argv)
    run_stage_work(lambda: run(args.model, args.params, args.overrides))


if __name__ == "__main__":  # the train stage's dvc.yaml command: only this module's closure
    main()
