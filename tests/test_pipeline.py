"""The whole DVC pipeline on a tiny config, in a copy of the repository."""

import json
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from quadtrav.config import params_text

from .conftest import TINY_SETS, run_dvc

CELLS = {  # a two-cell grid on the tiny train60 (the tiny train12 may hold a single class)
    "baseline-tiny": {"model": "baseline", "train_set": "train60", "optimizer": "adadelta"},
    "improved-tiny": {"model": "improved", "train_set": "train60", "optimizer": "adam"},
}


def tiny_pipeline_params(root: Path) -> str:
    cfg = OmegaConf.load(root / "params.yaml")
    cfg.terrain.size_m, cfg.terrain.resolution_m = 6.0, 0.1
    cfg.terrain.sets = OmegaConf.create(TINY_SETS)
    cfg.rollouts.merge_with({"trials_per_map": 4, "max_trials_per_map": 8,
                             "simulated_s_per_map": 16.0, "duration_s": 4.0,
                             "batch_size": 4})
    cfg.dataset.calibration.merge_with({"robots": 2, "duration_s": 4.0})
    cfg.models.baseline.train_set = "train60"
    cfg.train.merge_with({"max_samples": 3000, "max_epochs": 2, "batch_size": 64,
                          "progress_bar": False})
    cfg.ablation.merge_with({"seeds": [0, 1], "max_samples": 1000, "epoch_samples": 500,
                             "patience": 2})
    cfg.ablation.cells = OmegaConf.create(CELLS)
    cfg.evaluate.paper.baseline.cell = "baseline-tiny"
    cfg.evaluate.paper.improved.cell = "improved-tiny"
    cfg.evaluate.bootstrap.resamples = 50
    cfg.evaluate.maps.merge_with({"headings": 4, "stride": 10})
    cfg.navigate.merge_with({"episodes_per_terrain": 1, "timeout_s": 12.0, "workers": 1})
    cfg.navigate.episodes.merge_with({"min_distance_m": 1.5, "max_distance_m": 3.5})
    return params_text(cfg)


@pytest.mark.slow
def test_dvc_repro_runs_every_stage_then_only_what_changed(repo_copy: Path):
    def dvc(*args: str) -> str:
        return run_dvc(repo_copy, *args)

    (repo_copy / "params.yaml").write_text(tiny_pipeline_params(repo_copy))
    first = dvc("repro")
    stages = ("terrain", "rollouts", "dataset", "train@baseline", "train@improved",
              "ablation@baseline-tiny", "ablation@improved-tiny", "evaluate", "maps", "compare",
              "navigate")
    for stage in stages:
        assert f"Running stage '{stage}'" in first, stage
    for model in ("baseline", "improved"):
        assert (repo_copy / f"data/models/{model}/best.ckpt").is_file()
        metrics = json.loads((repo_copy / f"reports/train/{model}.json").read_text())
        assert 0.0 <= metrics["best_val_acc"] <= 1.0
    shown = json.loads(dvc("metrics", "show", "--json"))
    workspace = next(iter(shown.values()))["data"]
    for name in ("geometric", "baseline", "improved"):
        test = workspace[f"reports/metrics/{name}.json"]["data"]
        assert {"accuracy", "balanced_accuracy", "auc", "fpr"} <= set(test), name
    test_terrains = sorted(p.stem for p in (repo_copy / "data/terrains/test").glob("*.npz"))
    assert sorted(p.stem for p in (repo_copy / "reports/maps").glob("*.png")) == test_terrains
    report = (repo_copy / "reports/comparison.md").read_text()
    assert "| baseline | 12 heightmaps, 5-5-5, Adadelta | 82% |" in report
    assert "| improved | 60 heightmaps, 32-64-128, Adam | 96% |" in report
    assert all(f"| {cell} |" in report for cell in CELLS)
    navigation = workspace["reports/navigation.json"]["data"]
    assert set(navigation["sources"]) == {"none", "geometric", "baseline", "improved"}

    # the confusion data renders with DVC's confusion template
    html = repo_copy / "dvc_plots" / "index.html"
    dvc("plots", "show", "data/evaluation/confusion/improved.csv", "-o", str(html.parent))
    assert html.is_file() and "predicted" in html.read_text()

    cfg = OmegaConf.load(repo_copy / "params.yaml")
    cfg.models.improved.dropout = 0.25
    (repo_copy / "params.yaml").write_text(params_text(cfg))
    second = dvc("repro")
    for stage in ("train@improved", "ablation@improved-tiny", "evaluate", "maps", "compare",
                  "navigate"):
        assert f"Running stage '{stage}'" in second, stage
    for stage in ("terrain", "rollouts", "dataset", "train@baseline", "ablation@baseline-tiny"):
        assert f"Running stage '{stage}'" not in second, stage
