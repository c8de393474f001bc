"""The scaling stage: each of the paper's setups as a series over the training-map counts of
its ablation cells, in order, with compare's test figures."""

import json

import pytest

from quadtrav.config import compose, params_text
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.scaling import run, scaling


def comparison_of(cfg, accuracy_of=lambda cell: 0.5):
    cells = {}
    for cell in cfg.ablation.cells:
        figures = {"accuracy": accuracy_of(cell), "auc": 0.8, "fpr": 0.2, "best_val_acc": 0.7}
        cells[cell] = {"seeds": 3, "mean": figures, "std": {k: 0.01 for k in figures}}
    return {"cells": cells}


def test_the_profile_gives_five_points_per_setup_in_order_of_maps():
    cfg = compose(["+profile=scaling"])
    report = scaling(cfg, comparison_of(cfg, lambda cell: len(cell) / 100))
    assert set(report["series"]) == {"baseline", "improved"}
    for name, optimizer in (("baseline", "adadelta"), ("improved", "adam")):
        entry = report["series"][name]
        assert entry["optimizer"] == optimizer
        assert [p["maps"] for p in entry["points"]] == [12, 30, 60, 120, 240]
        assert [p["cell"] for p in entry["points"]] == [
            f"{name}-train{n}-{optimizer}" for n in (12, 30, 60, 120, 240)]
        first = entry["points"][0]
        assert first["accuracy"] == {"mean": len(first["cell"]) / 100, "std": 0.01}


def test_the_profile_grid_is_the_curve_under_the_default_budget():
    profile, default = compose(["+profile=scaling"]).ablation, compose().ablation
    assert sorted(profile.cells) == sorted(
        f"{name}-train{n}-{optimizer}" for name, optimizer in (("baseline", "adadelta"),
                                                               ("improved", "adam"))
        for n in (12, 30, 60, 120, 240))
    for cell in set(profile.cells) & set(default.cells):  # the points both grids have
        assert profile.cells[cell] == default.cells[cell]
    for key in ("seeds", "max_samples", "epoch_samples", "patience"):
        assert profile[key] == default[key], key


def test_the_default_grid_gives_the_papers_two_sizes_and_the_optimizer_swaps_stay_out():
    cfg = compose()
    report = scaling(cfg, comparison_of(cfg))
    assert [p["cell"] for p in report["series"]["improved"]["points"]] == [
        "improved-train12-adam", "improved-train60-adam"]  # not improved-train60-adadelta


def test_a_cell_compare_has_not_scored_is_one_error(tmp_path):
    cfg = compose()
    comparison = comparison_of(cfg)
    del comparison["cells"]["baseline-train60-adadelta"]
    with pytest.raises(QuadtravError, match="has no cell 'baseline-train60-adadelta'"):
        scaling(cfg, comparison)


def test_the_stage_writes_the_report_and_the_figure(tmp_path):
    cfg = compose()
    params = tmp_path / "params.yaml"
    params.write_text(params_text(cfg))
    (tmp_path / "comparison.json").write_text(json.dumps(comparison_of(cfg)))
    report = run(params, comparison=tmp_path / "comparison.json",
                 report_file=tmp_path / "scaling.json", figure_file=tmp_path / "scaling.png")
    assert json.loads((tmp_path / "scaling.json").read_text()) == report
    assert (tmp_path / "scaling.png").stat().st_size > 0
