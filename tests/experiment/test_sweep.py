"""Hydra sweeps of the experiment (``python -m quadtrav.train -m ...``): each job its own
MLflow run in the sweep's experiment, and the sweep's table in reports/sweeps/."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from quadtrav.errors import QuadtravError
from quadtrav.experiment.sweep import collect, write_summary

from ..conftest import run_module
from .conftest import TINY


def sweep(root: Path, name: str, *overrides: str) -> Path:
    result = run_module("quadtrav.train", "-m", *TINY, f"hydra.sweep.dir=multirun/{name}",
                        *overrides, cwd=root)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    return root / "multirun" / name


def sweep_runs(uri: str, name: str) -> list:
    client = MlflowClient(tracking_uri=uri)
    experiment = client.get_experiment_by_name(f"sweep-{name}")
    assert experiment is not None, f"no MLflow experiment sweep-{name}"
    return client.search_runs([experiment.experiment_id])


@pytest.mark.slow
def test_grid_sweep_trains_every_combination_into_one_experiment_and_a_table(
        exp_project: Path, isolated_mlflow):
    sweep(exp_project, "grid", "model.filters=[4],[4,8]", "optimizer=adam,sgd")

    runs = sweep_runs(isolated_mlflow, "grid")
    assert len(runs) == 4
    combos = {(r.data.tags["filters"], r.data.tags["optimizer"]) for r in runs}
    assert combos == {("4", "adam"), ("4", "sgd"), ("4-8", "adam"), ("4-8", "sgd")}
    for r in runs:
        tags = r.data.tags
        assert tags["sweep"] == "grid" and tags["model"] in ("cnn4", "cnn4-8")
        assert r.info.run_name == f"sweep-grid-{tags['sweep_job']}"
        assert "optimizer=" in tags["overrides"] and tags["git_commit"]
        assert 0.0 <= r.data.metrics["test_accuracy"] <= 1.0

    with open(exp_project / "reports/sweeps/grid.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(row["job"]) for row in rows] == [0, 1, 2, 3]
    assert {row["run_id"] for row in rows} == {r.info.run_id for r in runs}
    table = (exp_project / "reports/sweeps/grid.md").read_text()
    assert "Every job: `model=baseline" in table  # shared overrides once, above the table
    assert table.count("| `model.filters=") == 4 and table.count(" * |") == 1
    assert {row["overrides"] for row in rows} == {
        f"model.filters={f} optimizer={o}" for f in ("[4]", "[4,8]") for o in ("adam", "sgd")}
    assert (exp_project / "reports/sweeps/grid.png").stat().st_size > 0
    job = json.loads((exp_project / "multirun/grid/3/model.json").read_text())
    assert (job["optimizer"], job["model"]) == ("sgd", "cnn4-8")
    assert (exp_project / "multirun/grid/3/model/best.ckpt").is_file()


@pytest.mark.slow
def test_parallel_launcher_runs_jobs_in_worker_processes(exp_project: Path, isolated_mlflow):
    sweep(exp_project, "par", "hydra/launcher=parallel", "optimizer=adam,sgd")
    runs = sweep_runs(isolated_mlflow, "par")
    assert sorted(r.data.tags["optimizer"] for r in runs) == ["adam", "sgd"]
    assert len(collect(exp_project / "multirun/par")) == 2


@pytest.mark.slow
def test_optuna_sweeper_tunes_lr_and_dropout_on_validation_accuracy(exp_project: Path,
                                                                    isolated_mlflow):
    root = sweep(exp_project, "tune", "+tune=lr_dropout", "hydra.sweeper.n_trials=2")
    runs = sweep_runs(isolated_mlflow, "tune")
    assert len(runs) == 2
    lrs = {float(r.data.params["optimizer.lr"]) for r in runs}
    assert len(lrs) == 2 and all(1e-4 <= lr <= 1e-2 for lr in lrs)
    results = (root / "optimization_results.yaml").read_text()
    best = max(r.data.metrics["best_val_acc"] for r in runs)
    assert f"best_value: {best}" in results


def test_slurm_launcher_config_composes_to_submitit():
    result = run_module("quadtrav.train", "--cfg", "hydra", "-p", "hydra.launcher",
                        "hydra/launcher=slurm")
    assert result.returncode == 0, result.stderr
    assert "hydra_submitit_launcher.submitit_launcher.SlurmLauncher" in result.stdout
    assert "timeout_min: 60" in result.stdout


def test_summary_of_a_folder_without_finished_jobs_is_one_error(tmp_path: Path):
    (tmp_path / "sweep" / "0").mkdir(parents=True)
    with pytest.raises(QuadtravError, match="no finished job"):
        write_summary(tmp_path / "sweep", tmp_path / "reports")
    with pytest.raises(QuadtravError, match="no such sweep folder"):
        collect(tmp_path / "missing")
