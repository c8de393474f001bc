"""compare's checks of the headline metrics files' provenance and the setup text it builds
from the checkpoint records, on small files (no training; the stage itself on a trained
project is in test_stage.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from quadtrav.ablation.config import CellConfig
from quadtrav.errors import QuadtravError
from quadtrav.evaluate import compare
from tests.train.conftest import synthetic_set

TEST_SHA = "ab" * 32
RECORD = {
    "threshold": 0.5, "test_set": "test", "test_sha256": TEST_SHA,
    "checkpoint": "data/models/baseline/best.ckpt", "checkpoint_sha256": "cd" * 32,
    "info": {"model": "baseline", "optimizer": "adadelta", "seed": 0, "train_set": "train12",
             "val_set": "val", "epoch": 2, "val_acc": 0.8},
    "architecture": {"filters": [5, 5, 5], "kernel_size": 3},
}


def metrics_file(tmp_path: Path, provenance: dict | None) -> Path:
    row = {"accuracy": 0.8, **({} if provenance is None else {"provenance": provenance})}
    path = tmp_path / "baseline.json"
    path.write_text(json.dumps(row))
    return path


def refusal(path: Path, threshold: float = 0.5, test_sha: str = TEST_SHA) -> QuadtravError:
    with pytest.raises(QuadtravError) as caught:
        compare.headline_metrics(path, threshold, Path("data/datasets/test.npz"), test_sha)
    assert caught.value.where == str(path)
    assert "\n" not in str(caught.value)
    return caught.value


def test_a_metrics_file_scored_as_the_cells_are_is_read(tmp_path):
    path = metrics_file(tmp_path, RECORD)
    assert compare.headline_metrics(path, 0.5, Path("test.npz"), TEST_SHA)["accuracy"] == 0.8


def test_a_metrics_file_at_another_threshold_is_refused(tmp_path):
    error = refusal(metrics_file(tmp_path, RECORD), threshold=0.6)
    assert "scored at threshold 0.5" in error.problem
    assert "evaluate.threshold=0.6" in error.problem


def test_a_metrics_file_on_another_test_file_is_refused(tmp_path):
    error = refusal(metrics_file(tmp_path, RECORD), test_sha="ef" * 32)
    assert f"'test' of sha256 {TEST_SHA[:12]}" in error.problem
    assert f"data/datasets/test.npz has sha256 {'ef' * 6}" in error.problem


@pytest.mark.parametrize("provenance", [None, "old"])
def test_a_metrics_file_without_provenance_is_refused(tmp_path, provenance):
    error = refusal(metrics_file(tmp_path, provenance))
    assert "no provenance" in error.problem and "dvc repro evaluate" in error.problem


def test_a_missing_or_broken_metrics_file_is_one_error(tmp_path):
    assert "dvc repro evaluate" in refusal(tmp_path / "baseline.json").problem
    (tmp_path / "baseline.json").write_text("{")
    assert "cannot read metrics" in refusal(tmp_path / "baseline.json").problem


def test_a_record_without_the_checkpoints_info_is_one_error(tmp_path):
    path = metrics_file(tmp_path, {**RECORD, "info": {"model": "baseline"}})
    with pytest.raises(QuadtravError) as caught:
        compare.trained_setup(path, json.loads(path.read_text()))
    assert caught.value.where == str(path) and "dvc repro evaluate" in caught.value.problem


def test_setup_text_is_built_from_the_record_and_the_training_sets_terrains(tmp_path):
    setup = compare.trained_setup(Path("baseline.json"), {"provenance": RECORD})
    assert setup == {"train_set": "train12", "filters": [5, 5, 5], "optimizer": "adadelta",
                     "seed": 0}
    patch_set = synthetic_set(10, seed=0, name="train12")
    patch_set.meta["terrains"] = [f"t{i}" for i in range(12)]
    patch_set.save(tmp_path / "train12.npz")
    terrains = compare.terrain_count(tmp_path, "train12")
    assert terrains == 12
    assert compare.setup_text(setup, terrains) == "12 heightmaps (train12), 5-5-5, Adadelta, seed 0"
    assert compare.setup_text({**setup, "optimizer": "rmsprop"}, 1) == \
        "1 heightmap (train12), 5-5-5, rmsprop, seed 0"


def test_a_missing_training_set_is_one_error_naming_it(tmp_path):
    with pytest.raises(QuadtravError) as caught:
        compare.terrain_count(tmp_path, "train60")
    assert caught.value.where == str(tmp_path / "train60.npz")


def test_setup_differences_name_each_factor_that_is_not_the_cells():
    loaded = OmegaConf.create({"models": {"baseline": {"filters": [5, 5, 5]},
                                          "improved": {"filters": [32, 64, 128]}},
                               "optimizers": {"adadelta": {"name": "adadelta"},
                                              "adam": {"name": "adam"}}})
    trained = {"train_set": "train12", "filters": [5, 5, 5], "optimizer": "adadelta"}
    cell = compare.cell_setup(CellConfig("baseline", "train12", "adadelta"), loaded)
    assert cell == trained
    assert compare.setup_differences(trained, cell) == []
    other = compare.cell_setup(CellConfig("improved", "train60", "adam"), loaded)
    assert compare.setup_differences(trained, other) == [
        "trained on train12, not train60", "filters 5-5-5, not 32-64-128",
        "optimizer Adadelta, not Adam"]
