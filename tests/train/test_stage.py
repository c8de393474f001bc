"""The train stage as users run it: what it writes, MLflow, determinism, bad input."""

import csv
import json
from pathlib import Path

import pytest
import torch
from mlflow.tracking import MlflowClient

from quadtrav import tracking
from quadtrav.config import load_config, load_params
from quadtrav.train.checkpoint import load_checkpoint, read_checkpoint
from quadtrav.train.config import model_config
from quadtrav.train.data import load_patches
from quadtrav.train.stage import run

from ..conftest import assert_one_line_error, run_module
from .conftest import synthetic_set, tiny_params


def train(project: Path, monkeypatch, model: str = "baseline", **kwargs) -> dict:
    monkeypatch.chdir(project)
    return run(model, **kwargs)


def test_writes_checkpoint_metrics_curves_and_one_mlflow_run(project, monkeypatch,
                                                             isolated_mlflow):
    metrics = train(project, monkeypatch, overrides=["train.seed=11"])
    assert metrics["best_val_acc"] >= 0.95
    assert metrics == json.loads((project / "reports/train/baseline.json").read_text())
    assert metrics["train_samples"] == 800 and metrics["val_samples"] == 300
    assert 1 <= metrics["best_epoch"] <= metrics["epochs_run"] <= metrics["max_epochs"] == 3
    assert 0 < metrics["wall_s_to_best"] <= metrics["wall_s"]
    assert metrics["train_samples_per_s"] > 0

    with open(project / "reports/train/baseline_curves.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(r["epoch"]) for r in rows] == list(range(1, metrics["epochs_run"] + 1))
    assert set(rows[0]) == {"epoch", "train_loss", "train_acc", "val_loss", "val_acc"}
    assert max(float(r["val_acc"]) for r in rows) == pytest.approx(metrics["best_val_acc"])

    # the checkpoint is the best epoch, and reproduces its validation accuracy
    cfg = model_config(load_params(project / "params.yaml"), "baseline")
    net = load_checkpoint(project / "data/models/baseline/best.ckpt", cfg)
    assert read_checkpoint(project / "data/models/baseline/best.ckpt")["info"]["epoch"] == \
        metrics["best_epoch"]
    val = load_patches(project / "data/datasets/val.npz")
    with torch.no_grad():
        predicted = net(val.patches.float()).argmax(1)
    assert (predicted == val.labels).float().mean().item() == pytest.approx(
        metrics["best_val_acc"], abs=1e-6)

    client = MlflowClient(tracking_uri=isolated_mlflow)
    experiment = client.get_experiment_by_name(tracking.DEFAULT_EXPERIMENT)
    (mlflow_run,) = client.search_runs(
        [experiment.experiment_id], "attributes.run_name = 'train-baseline-adadelta-s11'")
    assert mlflow_run.info.status == "FINISHED"
    run_file = project / "data/models/baseline/run.json"
    assert json.loads(run_file.read_text()) == {"run_id": mlflow_run.info.run_id}
    tags = mlflow_run.data.tags
    assert tags["stage"] == "train" and tags["model"] == "baseline"
    assert tags["optimizer"] == "adadelta" and tags["seed"] == "11" and tags["git_commit"]
    assert len(tags["dataset_hash"]) == 64 and len(tags["train_sha256"]) == 64
    params = mlflow_run.data.params
    assert params["models.baseline.filters"] == "[5, 5, 5]"
    assert params["model.optimizer.name"] == "adadelta"
    assert params["terrain.size_m"]  # the whole resolved config
    history = client.get_metric_history(mlflow_run.info.run_id, "val_acc")
    assert [m.step for m in history] == list(range(1, metrics["epochs_run"] + 1))
    assert mlflow_run.data.metrics["epochs_to_best"] == metrics["best_epoch"]
    artifacts = {a.path for a in client.list_artifacts(mlflow_run.info.run_id, "checkpoint")}
    assert artifacts == {"checkpoint/best.ckpt"}


def test_same_seed_same_metrics_and_weights(project, monkeypatch, tmp_path):
    first = train(project, monkeypatch, models_dir=tmp_path / "a", reports_dir=tmp_path / "ra")
    second = train(project, monkeypatch, models_dir=tmp_path / "b", reports_dir=tmp_path / "rb")
    curves = [(tmp_path / r / "baseline_curves.csv").read_text() for r in ("ra", "rb")]
    assert curves[0] == curves[1]
    assert first["best_val_loss"] == second["best_val_loss"]
    weights = [read_checkpoint(tmp_path / d / "baseline/best.ckpt")["state_dict"]
               for d in ("a", "b")]
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])


def test_improved_model_trains_to_high_accuracy(tmp_path, monkeypatch):
    """The improved architecture (batchnorm, dropout, Adam) on 24 x 24 patches."""
    (tmp_path / "params.yaml").write_text(tiny_params())
    data = tmp_path / "data/datasets"
    synthetic_set(600, seed=5, patch=24).save(data / "train60.npz")
    synthetic_set(200, seed=6, patch=24).save(data / "val.npz")
    # Three passes: its zero-sum first layer sees the steps' edges only, not their height
    # over the ground, and needs more than two passes over 600 patches to learn them.
    metrics = train(tmp_path, monkeypatch, "improved", overrides=["train.max_samples=2400"])
    assert metrics["best_val_acc"] >= 0.9
    assert metrics["epochs_run"] == metrics["max_epochs"] == 3  # train.max_epochs caps it


def test_group_override_composes_conf_instead_of_params(project):
    cfg, source = load_config(project / "params.yaml", ["optimizer@models.baseline.optimizer=sgd",
                                                        "train.seed=3"])
    assert source.startswith("conf/")
    assert cfg.models.baseline.optimizer.name == "sgd" and cfg.train.seed == 3
    cfg, source = load_config(project / "params.yaml", ["train.seed=3"])
    assert source == str(project / "params.yaml") and cfg.models.baseline.optimizer.name == \
        "adadelta"


def stage(project: Path, *args: str):
    return run_module("quadtrav.train", "--model", "baseline", *args, cwd=project)


def test_missing_dataset_is_one_line(project):
    (project / "data/datasets/train12.npz").unlink()
    result = stage(project)
    assert_one_line_error(result, "train12.npz", "no such dataset file")
    assert not (project / "reports").exists() and not (project / "data/models").exists()


def test_corrupt_dataset_is_one_line(project):
    path = project / "data/datasets/val.npz"
    path.write_bytes(path.read_bytes()[:1000])
    assert_one_line_error(stage(project), "val.npz", "cannot read dataset")


def test_one_class_dataset_is_one_line(project):
    synthetic_set(100, seed=7, traversable_share=1.0).save(project / "data/datasets/train12.npz")
    assert_one_line_error(stage(project), "train12.npz", "labels are traversable")


def test_config_mistakes_are_one_line(project):
    assert_one_line_error(stage(project, "models.baseline.dropuot=0.1"),
                          "models.baseline.dropuot", "unknown key")
    result = run_module("quadtrav.train", "--model", "deeper", cwd=project)
    assert_one_line_error(result, "models.deeper", "no such model")
    assert_one_line_error(stage(project, "train.val_set=train12"), "train.val_set",
                          "also the training set")
