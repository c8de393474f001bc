"""The whole DVC pipeline on a tiny config, in a copy of the repository."""

import json
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from quadtrav.config import params_text

from .conftest import TINY_SETS, run_dvc


def tiny_pipeline_params(root: Path) -> str:
    cfg = OmegaConf.load(root / "params.yaml")
    cfg.terrain.size_m, cfg.terrain.resolution_m = 6.0, 0.1
    cfg.terrain.sets = OmegaConf.create(TINY_SETS)
    cfg.rollouts.merge_with({"trials_per_map": 4, "max_trials_per_map": 8,
                             "simulated_s_per_map": 16.0, "duration_s": 4.0,
                             "batch_size": 4})
    cfg.dataset.calibration.merge_with({"robots": 2, "duration_s": 4.0})
    cfg.models.baseline.train_set = "train60"  # tiny train12 may hold a single class
    cfg.train.merge_with({"max_samples": 3000, "max_epochs": 2, "batch_size": 64,
                          "progress_bar": False})
    return params_text(cfg)


@pytest.mark.slow
def test_dvc_repro_runs_every_stage_then_only_what_changed(repo_copy: Path):
    def dvc(*args: str) -> str:
        return run_dvc(repo_copy, *args)

    (repo_copy / "params.yaml").write_text(tiny_pipeline_params(repo_copy))
    first = dvc("repro", "train@baseline", "train@improved")
    for stage in ("terrain", "rollouts", "dataset", "train@baseline", "train@improved"):
        assert f"Running stage '{stage}'" in first, stage
    for model in ("baseline", "improved"):
        assert (repo_copy / f"data/models/{model}/best.ckpt").is_file()
        metrics = json.loads((repo_copy / f"reports/train/{model}.json").read_text())
        assert 0.0 <= metrics["best_val_acc"] <= 1.0

    cfg = OmegaConf.load(repo_copy / "params.yaml")
    cfg.models.improved.dropout = 0.25
    (repo_copy / "params.yaml").write_text(params_text(cfg))
    second = dvc("repro", "train@baseline", "train@improved")
    assert "Running stage 'train@improved'" in second
    for stage in ("terrain", "rollouts", "dataset", "train@baseline"):
        assert f"Running stage '{stage}'" not in second, stage
