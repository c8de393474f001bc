"""The ``experiment`` stage: the top-level model and optimizer, trained and scored."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from quadtrav import tracking
from quadtrav.config import compose, load_config
from quadtrav.experiment.config import training_config
from quadtrav.experiment.run import model_label

from ..conftest import assert_one_line_error, run_module
from .conftest import TINY


def test_trains_scores_and_logs_one_named_tagged_run(exp_project: Path, isolated_mlflow):
    # a group override (optimizer=adam; the baseline's file says adadelta) composes conf/
    # with every override, as dvc exp run -S does
    result = run_module("quadtrav.experiment", *TINY, "optimizer=adam", "experiment.seed=4",
                        cwd=exp_project)
    assert result.returncode == 0, result.stderr
    metrics = json.loads((exp_project / "reports/experiment.json").read_text())
    assert metrics["model"] == "baseline" and metrics["optimizer"] == "adam"
    assert metrics["train_set"] == "train12" and metrics["eval_set"] == "test"
    assert metrics["best_val_acc"] >= 0.9 and metrics["test_accuracy"] >= 0.9  # separable
    assert 0.0 <= metrics["test_fpr"] <= 1.0 and metrics["train_samples"] == 600
    assert (exp_project / "data/experiment/best.ckpt").is_file()
    assert (exp_project / "reports/experiment_curves.csv").read_text().startswith("epoch,")

    client = MlflowClient(tracking_uri=isolated_mlflow)
    experiment = client.get_experiment_by_name(tracking.DEFAULT_EXPERIMENT)
    (run,) = client.search_runs([experiment.experiment_id],
                                "attributes.run_name = 'experiment-baseline-adam-s4'")
    run_id = json.loads((exp_project / "data/experiment/run.json").read_text())["run_id"]
    assert run.info.run_id == run_id
    tags = run.data.tags
    assert (tags["model"], tags["optimizer"], tags["seed"]) == ("baseline", "adam", "4")
    assert tags["experiment"] == "1" and tags["filters"] == "5-5-5"
    assert tags["train_set"] == "train12" and tags["test_set"] == "test"
    assert len(tags["dataset_hash"]) == 64 and tags["git_commit"]
    assert run.data.metrics["test_accuracy"] == metrics["test_accuracy"]
    assert run.data.params["model.optimizer.name"] == "adam"


def test_the_experiment_trains_under_its_own_budget_with_the_top_level_optimizer():
    cfg = compose(["model=baseline", "optimizer=adam", "experiment.max_samples=7000",
                   "experiment.epoch_samples=3500"])
    assert cfg.model.optimizer.name == "adam"  # conf/config.yaml: model.optimizer: ${optimizer}
    assert cfg.models.baseline.optimizer.name == "adadelta"  # the headline model untouched
    training, experiment = training_config(cfg)
    assert list(training.models) == ["experiment"]
    assert training.models.experiment.optimizer.name == "adam"
    assert training.train.max_samples == 7000 == experiment.max_samples
    assert cfg.train.max_samples != 7000  # the caller's config is not changed


def test_model_label_names_a_configured_model_or_its_filters():
    assert model_label(compose(["model=improved"])) == "improved"
    assert model_label(compose(["model=baseline", "optimizer=sgd"])) == "baseline"
    assert model_label(compose(["model=improved", "model.filters=[16,32,64]"])) == \
        "cnn16-32-64"


def test_missing_eval_set_is_one_line_before_training(exp_project: Path):
    (exp_project / "data/datasets/test.npz").unlink()
    result = run_module("quadtrav.experiment", cwd=exp_project)
    assert_one_line_error(result, "test.npz", "dvc repro dataset")
    assert not (exp_project / "data/experiment").exists()


def test_config_mistakes_are_one_line(exp_project: Path):
    assert_one_line_error(run_module("quadtrav.experiment", "experiment.max_samples=0",
                                     cwd=exp_project), "experiment.max_samples", "at least 1")
    cfg = OmegaConf.load(exp_project / "params.yaml")
    cfg.experiment.seeed = 1
    (exp_project / "params.yaml").write_text(OmegaConf.to_yaml(cfg))
    assert_one_line_error(run_module("quadtrav.experiment", cwd=exp_project),
                          "experiment.seeed", "unknown key")


def matching_cell_params(project: Path) -> None:
    """An ablation grid whose one cell, seed 0, is what the experiment trains: the top-level
    model (the baseline) with the top-level optimizer (adam), under the same budget."""
    cfg = OmegaConf.load(project / "params.yaml")
    cfg.ablation.merge_with({"seeds": [0], "max_samples": cfg.experiment.max_samples,
                             "epoch_samples": cfg.experiment.epoch_samples,
                             "patience": cfg.experiment.patience})
    cfg.ablation.cells = {"same": {"model": "baseline", "train_set": "train12",
                                   "optimizer": "adam"}}
    (project / "params.yaml").write_text(OmegaConf.to_yaml(cfg))


@pytest.mark.slow
def test_an_experiment_the_ablation_trained_is_reused_not_trained_again(
        exp_project: Path, isolated_mlflow, monkeypatch):
    from quadtrav.ablation import stage as ablation_stage
    from quadtrav.experiment import stage as experiment_stage
    from quadtrav.experiment.run import ablation_seed_for
    from quadtrav.train import stage as train_stage

    monkeypatch.chdir(exp_project)
    matching_cell_params(exp_project)
    ablation_stage.run(["same"])
    seed_dir = exp_project / "data/ablation/same/s0"

    def no_training(*args, **kwargs):
        raise AssertionError("trained what the ablation grid had trained")

    monkeypatch.setattr(train_stage, "train_model", no_training)
    result = experiment_stage.run()
    assert (exp_project / "data/experiment/best.ckpt").read_bytes() == \
        (seed_dir / "best.ckpt").read_bytes()
    seed_metrics = json.loads((exp_project / "data/ablation/same/s0.json").read_text())
    assert result["best_val_acc"] == seed_metrics["best_val_acc"]
    assert 0.0 <= result["test_accuracy"] <= 1.0
    assert (exp_project / "reports/experiment_curves.csv").read_text() == \
        (exp_project / "data/ablation/same/s0_curves.csv").read_text()
    run = MlflowClient(tracking_uri=isolated_mlflow).get_run(
        json.loads((exp_project / "data/experiment/run.json").read_text())["run_id"])
    assert run.data.tags["reused_from"] == "ablation same s0"
    assert run.data.tags["reused_run_id"] == json.loads((seed_dir / "run.json").read_text())[
        "run_id"] != run.info.run_id
    assert run.data.metrics["test_accuracy"] == result["test_accuracy"]

    # anything that changes what would be learned finds no seed to reuse
    cfg, _ = load_config(exp_project / "params.yaml", [])
    data, ablation = Path("data/datasets"), Path("data/ablation")  # as the stages name them
    assert ablation_seed_for(training_config(cfg)[0], data, ablation) is not None
    cfg.experiment.num_threads = 3  # speed only
    assert ablation_seed_for(training_config(cfg)[0], data, ablation) is not None
    for key, value in (("seed", 1), ("max_samples", 1600)):
        changed = copy.deepcopy(cfg)
        changed.experiment[key] = value
        assert ablation_seed_for(training_config(changed)[0], data, ablation) is None, key
    changed = copy.deepcopy(cfg)
    changed.optimizer.lr = 0.5
    assert ablation_seed_for(training_config(changed)[0], data, ablation) is None
    assert ablation_seed_for(training_config(cfg)[0], data, ablation) is not None  # untouched
    with open(data / "val.npz", "ab") as handle:  # other validation data
        handle.write(b"\0")
    assert ablation_seed_for(training_config(cfg)[0], data, ablation) is None


def test_at_the_committed_params_the_experiment_is_the_ablation_cells_seed_0():
    """What the default experiment trains equals what the ablation's improved-train60-adam
    seed 0 trained, but for what changes no result (:data:`NOT_RESULTS`), so `dvc repro`
    takes it from the ablation instead of training it again."""
    from quadtrav.ablation.stage import seed_config
    from quadtrav.config import load_params
    from quadtrav.experiment.run import MODEL_KEY, NOT_RESULTS
    from tests.conftest import ROOT

    params = ROOT / "params.yaml"
    experiment, _ = training_config(load_params(params), params)
    cell, model = seed_config(params, [], "improved-train60-adam", 0)

    def comparable(cfg, key: str) -> tuple[dict, dict]:
        train = OmegaConf.to_container(cfg.train, resolve=True)
        return (OmegaConf.to_container(cfg.models[key], resolve=True),
                {k: v for k, v in train.items() if k not in NOT_RESULTS})

    assert comparable(experiment, MODEL_KEY) == comparable(cell, model)
