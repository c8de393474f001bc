"""The ``experiment`` stage: the top-level model and optimizer, trained and scored."""

from __future__ import annotations

import json
from pathlib import Path

from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from quadtrav import tracking
from quadtrav.config import compose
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
    cfg = compose(["model=baseline", "optimizer=adam", "experiment.max_samples=7000"])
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
